from glob import glob

from setuptools import find_packages, setup

package_name = 'icub_grasp_recorder'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/foxglove', glob('foxglove/*.json')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='icub-grasp maintainers',
    maintainer_email='maintainers@icub-grasp.example.org',
    description='The graph recorded to a ros2 bag (MCAP) and shown live in Foxglove.',
    license='BSD-3-Clause',
    entry_points={'console_scripts': [
        'recorder_node = icub_grasp_recorder.recorder_node:main',
        'foxglove_bridge_node = icub_grasp_recorder.foxglove_bridge_node:main',
    ]},
)
