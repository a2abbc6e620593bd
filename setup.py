"""Install uav_dmpc as an ament_python package (colcon) or with pip (the venv of `make setup`)."""
import os
import runpy
from glob import glob

from setuptools import find_packages, setup

package_name = 'uav_dmpc'
# the tools and nodes are named once, in uav_dmpc/tools.py (read here without importing the package)
TOOLS = runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), 'uav_dmpc', 'tools.py'))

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
    extras_require={'quadrotors': ['crazyflow']},   # plant.model crazyflow (core/quadrotor.py)
    zip_safe=True,
    maintainer='uav_dmpc developers',
    maintainer_email='uav-dmpc@example.org',
    description='Distributed MPC formation control of a UAV swarm with live cooperative-capability metrics.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': TOOLS['console_scripts']()},
)
