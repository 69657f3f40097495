from glob import glob

from setuptools import find_packages, setup

package_name = 'icub_contact_evaluator'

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
    description='Fingertip contact detection from tactile and Hall-effect sensing (paper V-B).',
    license='BSD-3-Clause',
    entry_points={'console_scripts': [
        'contact_evaluator_node = icub_contact_evaluator.contact_evaluator_node:main',
        'calibrate_contacts = icub_contact_evaluator.contact_evaluator_node:calibrate_main',
    ]},
)
