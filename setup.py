# setuptools needs this stub only for cffi's documented build hook; all
# metadata lives in pyproject.toml.
from setuptools import setup

setup(cffi_modules=["pyfc/_build_core.py:ffibuilder"])
