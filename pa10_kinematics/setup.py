import os

from setuptools import find_packages, setup

package_name = 'pa10_kinematics'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        (os.path.join('share', package_name), ['package.xml']),
        (os.path.join('share', package_name), ['config/pa10_model.yaml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='PA10 suite maintainers',
    maintainer_email='pa10-suite@example.org',
    description='PA10 model, FK, Jacobian, arm angle, analytic IK, URDF, the ik_service and servo nodes.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'ik_service = pa10_kinematics.nodes.ik_service:main',
            'servo = pa10_kinematics.nodes.servo:main',
            'urdf = pa10_kinematics.urdf:main',
        ],
    },
)
