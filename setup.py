"""Builds the compiled per-tick kernels (``mcret._native``, native/); everything else is in pyproject.toml."""

import sys
from pathlib import Path

from pybind11.setup_helpers import Pybind11Extension, build_ext
from setuptools import setup


def eigen_include() -> str:
    """The Eigen headers of the ``cmeel-eigen`` build requirement (site-packages/cmeel.prefix/include/eigen3)."""
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "include" / "eigen3"
        if (candidate / "Eigen" / "Dense").is_file():
            return str(candidate)
    raise RuntimeError("Eigen headers not found: the build needs the cmeel-eigen package (pyproject build-system)")


native = Pybind11Extension(
    "mcret._native",
    sorted(str(p) for p in Path("native").glob("*.cpp")),
    include_dirs=[eigen_include()],
    cxx_std=17,
    # -O3 and no -march: the wheel may be cached and reused on another CPU of the same architecture
    extra_compile_args=["-O3", "-g", "-DEIGEN_NO_DEBUG", "-fvisibility=hidden"],
)

setup(ext_modules=[native], cmdclass={"build_ext": build_ext})
