"""Bit-exact pure-Python model of the C engine, mirroring ``engine_c/csrc/`` file by file.

Every value is a Python int holding the same bits as the C integer; each
place that compensates for C semantics says so in a one-line comment.
"""
