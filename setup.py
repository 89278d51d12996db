# setuptools needs this stub only for cffi's documented build hook; all
# metadata lives in pyproject.toml.
import copy
import os

from setuptools import setup
from setuptools.command.build_ext import build_ext


class BuildExtOwnObjects(build_ext):
    """Each extension compiles into its own temporary folder: pyfc._core and
    pyfc._core_f32 compile the same C files with other macros, and would
    otherwise share (and, built in parallel, overwrite) their object files."""

    def build_extension(self, ext):
        cmd = copy.copy(self)
        cmd.build_temp = os.path.join(self.build_temp, ext.name)
        build_ext.build_extension(cmd, ext)


# cffi compiles both extensions against CPython's limited API (pyfc/_core.abi3.so): one wheel,
# tagged cp310-abi3, serves every CPython from 3.10 (requires-python) on
setup(cffi_modules=["pyfc/_build_core.py:core", "pyfc/_build_core.py:core_f32"],
      cmdclass={"build_ext": BuildExtOwnObjects},
      options={"bdist_wheel": {"py_limited_api": "cp310"}})
