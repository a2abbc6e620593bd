"""Install uav_dmpc as an ament_python package (colcon) or with pip (the venv of `make setup`)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'uav_dmpc'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*', 'bench']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml') + glob('config/*.json')),
        ('share/' + package_name + '/config/scenarios', glob('config/scenarios/*.yaml')),
    ],
    python_requires='>=3.10',
    install_requires=['setuptools', 'numpy', 'casadi', 'pyyaml', 'rosbags', 'matplotlib', 'plotly', 'foxglove-sdk'],
    zip_safe=True,
    maintainer='uav_dmpc developers',
    maintainer_email='uav-dmpc@example.org',
    description='Distributed MPC formation control of a UAV swarm with live cooperative-capability metrics.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'agent = uav_dmpc.ros.agent_node:main',
            'leader = uav_dmpc.ros.leader_node:main',
            'metrics = uav_dmpc.ros.metrics_node:main',
            'recorder = uav_dmpc.ros.recorder_node:main',
            'world = uav_dmpc.ros.world_node:main',
            'bringup = uav_dmpc.bringup:main',
            'sim = uav_dmpc.sim:main',
            'tune = uav_dmpc.tune:main',
            'topic = uav_dmpc.topic:main',
            'replay = uav_dmpc.replay:main',
            'export = uav_dmpc.export:main',
            'plot = uav_dmpc.plot:main',
            'reproduce = uav_dmpc.reproduce:main',
            'evaluate = uav_dmpc.evaluate:main',
            'stability = uav_dmpc.stability:main',
            'report = uav_dmpc.report:main',
        ],
    },
)
