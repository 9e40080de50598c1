import os

from setuptools import find_packages, setup

package_name = 'pa10_teleop'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        (os.path.join('share', package_name), ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='PA10 suite maintainers',
    maintainer_email='pa10-suite@example.org',
    description=(
        'Phantom Omni (Geomagic Touch) teleoperation of the PA10: the teleop bridge and an Omni simulator.'
    ),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'omni_sim = pa10_teleop.nodes.omni_sim:main',
            'omni_bridge = pa10_teleop.nodes.omni_bridge:main',
            'key_teleop = pa10_teleop.nodes.key_teleop:main',
        ],
    },
)
