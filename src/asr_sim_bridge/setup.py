from setuptools import find_packages, setup

PACKAGE = 'asr_sim_bridge'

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
    description='The simulated world: scenes, user meshes, the Kinect + robot simulation and the scripted tour.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            f'demo_publisher = {PACKAGE}.demo_publisher_node:main',
            f'sim_bridge = {PACKAGE}.sim_bridge_node:main',
            f'scripted_tour = {PACKAGE}.tour_node:main',
            f'robot_twin = {PACKAGE}.robot_twin_node:main',
        ],
    },
)
