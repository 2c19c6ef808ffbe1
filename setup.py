"""Only here because pyproject.toml cannot declare cffi's ``cffi_modules``."""

from setuptools import setup

setup(
    cffi_modules=[
        "engine_c/build_engine.py:ffibuilder",
        "firmware_bridge/firmware/build_decoder.py:ffibuilder",
    ],
)
