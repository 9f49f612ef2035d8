from setuptools import find_packages, setup

PACKAGE = 'asr_mapping'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={f'{PACKAGE}.native': ['*.cpp', '*.h']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ASR maintainers',
    maintainer_email='maintainers@active-scene-recon.org',
    description='Voxel occupancy and Gaussian surfel mapping, ROIs, viewpoint scoring and offline refinement.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        f'mapping = {PACKAGE}.mapping_node:main',
        f'asr_map_refine = {PACKAGE}.refine_cli:main',
    ]},
)
