from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(
    **generate_distutils_setup(
        packages=["fbet", "fbet.core", "fbet.nodes", "fbet.sim", "fbet.sim_nodes", "fbet.bench"],
        package_dir={"": "src"},
    )
)
