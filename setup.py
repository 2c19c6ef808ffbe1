"""Only here because pyproject.toml cannot declare cffi's ``cffi_modules``."""

from setuptools import setup

setup(
    cffi_modules=[
        # the match-time engine (API mode, strict warnings on the engine's own files)
        "engine_c/build_engine.py:ffibuilder",
        # float -> Q16 frame quantiser outside the engine core, so Engine.step is one C call
        "engine_c/host/build_host.py:ffibuilder",
        # timing loops for `mirosot bench engine` (the core itself has no clock)
        "engine_c/bench/build_bench.py:ffibuilder",
        # the robot-side radio decoder, compiled for host tests
        "firmware_bridge/firmware/build_decoder.py:ffibuilder",
    ],
)
