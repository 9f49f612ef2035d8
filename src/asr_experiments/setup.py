from setuptools import find_packages, setup

PACKAGE = 'asr_experiments'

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
    description='Experiments on the simulated world: the headless runner, evaluation, data collection, reports and '
                'map metrics against the ground truth.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        f'asr_headless = {PACKAGE}.headless_cli:main',
        f'asr_evaluate = {PACKAGE}.evaluate_cli:main',
        f'asr_select = {PACKAGE}.select_cli:main',
        f'asr_collect = {PACKAGE}.collect_cli:main',
        f'asr_episode_report = {PACKAGE}.report_cli:main',
        f'asr_map_metrics = {PACKAGE}.metrics_cli:main',
    ]},
)
