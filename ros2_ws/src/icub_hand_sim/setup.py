from glob import glob

from setuptools import find_packages, setup

package_name = 'icub_hand_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/model', glob('model/*.xml') + ['model/README.md']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='icub-grasp maintainers',
    maintainer_email='maintainers@icub-grasp.example.org',
    description='MuJoCo model of the right iCub hand and hand_sim_node.',
    license='BSD-3-Clause',
    entry_points={'console_scripts': [
        'hand_sim_node = icub_hand_sim.hand_sim_node:main',
    ]},
)
