"""The one source of the version of the ``bondgraph-twin`` distribution.

``pyproject.toml`` reads it (``[tool.setuptools.dynamic]``), and both :mod:`bondgraph` and
:mod:`stages` export it as ``__version__``.
"""

__version__ = "0.1.0"
