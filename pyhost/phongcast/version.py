"""The package's version, for --version and the EXR's metadata: the one place it is written
(pyproject.toml reads it from here). A constant, not importlib.metadata's lookup, because that
import alone cost 27 ms of every command's start-up (python -X importtime)."""

VERSION = "0.1.0"
