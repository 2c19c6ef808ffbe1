"""On-site bridge: radio protocol, serial transports, vision/referee inputs and match logs.

The match computer's side of the system. Never imports ``host_trainer``.
"""
