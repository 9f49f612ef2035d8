from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'asr_policy'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/checkpoints', glob('checkpoints/*.pt')),  # the shipped models of the learned policy
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ASR maintainers',
    maintainer_email='maintainers@active-scene-recon.org',
    description='Viewpoint selection: the ActiveGS-style expert, baselines and the learned policy, paths on the '
                'graph, rewards, the decision loop and the policy node; dataset and training of the learned policy.',
    license='Apache-2.0',
    entry_points={'console_scripts': [
        f'policy = {PACKAGE}.policy_node:main',
        f'asr_dataset = {PACKAGE}.dataset_cli:main',
        f'asr_train = {PACKAGE}.train_cli:main',
    ]},
)
