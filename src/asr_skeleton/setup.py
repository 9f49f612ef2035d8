from setuptools import find_packages, setup

PACKAGE = 'asr_skeleton'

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
    description='3D skeleton graph of free space, ROI-driven candidate viewpoints, node features and the BEV image.',
    license='Apache-2.0',
    entry_points={'console_scripts': [f'skeleton = {PACKAGE}.skeleton_node:main']},
)
