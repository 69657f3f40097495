from glob import glob

from setuptools import find_packages, setup

package_name = 'icub_grasp_planner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='icub-grasp maintainers',
    maintainer_email='maintainers@icub-grasp.example.org',
    description='Touch-phase trajectory planner robust to object position uncertainty.',
    license='BSD-3-Clause',
    entry_points={'console_scripts': [
        'planner_node = icub_grasp_planner.planner_node:main',
        'plan_client = icub_grasp_planner.plan_client:main',
    ]},
)
