from glob import glob

from setuptools import find_packages, setup

package_name = 'icub_grasp_demos'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='icub-grasp maintainers',
    maintainer_email='maintainers@icub-grasp.example.org',
    description='Experiments A and B and the Towers of Hanoi demo, as clients of the node graph.',
    license='BSD-3-Clause',
    entry_points={'console_scripts': [
        'experiment_a = icub_grasp_demos.experiment_a:main',
        'experiment_b = icub_grasp_demos.experiment_b:main',
        'hanoi = icub_grasp_demos.hanoi_player:main',
        'wait_for_nodes = icub_grasp_demos.node_client:wait_for_nodes_main',
    ]},
)
