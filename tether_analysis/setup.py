from setuptools import find_packages, setup

PACKAGE = "tether_analysis"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"lib/{PACKAGE}", ["scripts/analysis"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "matplotlib", "tether_sim", "tether_msgs_py"],
    zip_safe=False,
    maintainer="tethersim maintainers",
    maintainer_email="maintainers@tethersim.dev",
    description="Stability analysis and spectra of the tethered subsatellite model.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["tether = tether_analysis.cli:main"]},
)
