"""Support shared by ``tests/`` and ``bench/``: the slow reference implementations, the cases
they run, a ``drivetune serve`` child process, a TCP proxy, waiting helpers.

Outside the wheel (``[tool.setuptools.packages.find]`` includes ``drivetune*`` only): nothing in
``drivetune/`` imports it, and ``bench/`` imports it instead of ``tests/``.
"""
