from setuptools import find_packages, setup

package_name = 'icub_hand_description'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['right_hand.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/urdf', ['urdf/right_hand.urdf']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='icub-grasp maintainers',
    maintainer_email='maintainers@icub-grasp.example.org',
    description='The one description of the right iCub hand: geometry, joints, motors, couplings.',
    license='BSD-3-Clause',
    entry_points={'console_scripts': [
        'write_urdf = icub_hand_description.urdf:main',
    ]},
)
