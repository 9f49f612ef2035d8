from setuptools import find_packages, setup

PACKAGE = 'asr_common'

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
    description='What every package and the robot need without the simulator: geometry, errors, ROS conversions, '
                'node runtime and parameters, pairing by stamp, threads; the recorder, bag tools and launcher.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            f'episode_recorder = {PACKAGE}.recorder_node:main',
            f'asr_launch = {PACKAGE}.launch_cli:main',
            f'asr_bag_repair = {PACKAGE}.bag.repair_cli:main',
            f'asr_bag_info = {PACKAGE}.bag.info_cli:main',
            f'asr_bag_play = {PACKAGE}.bag_player_node:main',
            f'asr_bag_export = {PACKAGE}.bag.export_cli:main',
        ],
    },
)
