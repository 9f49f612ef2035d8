from setuptools import find_packages, setup

PACKAGE = 'asr_robot'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ASR maintainers',
    maintainer_email='maintainers@active-scene-recon.org',
    description="Robot adapters: the camera pose from a real base's odometry and mount, and the episode status "
                "from its navigation stack.",
    license='Apache-2.0',
    entry_points={'console_scripts': [
        f'camera_pose = {PACKAGE}.camera_pose_node:main',
        f'nav_monitor = {PACKAGE}.nav_monitor_node:main',
    ]},
)
