import os

from setuptools import find_packages, setup

package_name = 'pa10_driver'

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
    description='PA10 driver: 2 ms servo loop, simulated arm, the real controller over ARCNET, and its emulator.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'driver = pa10_driver.nodes.driver:main',
            'arcnet_emulator = pa10_driver.emulator:main',
        ],
    },
)
