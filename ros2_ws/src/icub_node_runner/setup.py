from setuptools import find_packages, setup

package_name = 'icub_node_runner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='icub-grasp maintainers',
    maintainer_email='maintainers@icub-grasp.example.org',
    description='Main loop, executor and readers of the icub-grasp nodes; launcher; ROS domains.',
    license='BSD-3-Clause',
    entry_points={'console_scripts': []},
)
