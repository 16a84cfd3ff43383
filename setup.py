"""Build hook: the packages that discovery cannot see.

Everything else is declared in ``pyproject.toml``. The model assets stay a top-level data folder in
the repository (the menagerie layout, ``assets/``); a wheel ships them inside ``low_layer`` as
``low_layer/assets/`` (see ``low_layer.model.ASSET_DIR``). ``find_packages`` only finds folders that
exist under their package name and hold an ``__init__.py``, so this adds the mapped assets and the
data folders (each arm's model, the shipped specs and protocols), found as namespace packages:
setuptools would otherwise warn of them as importable folders left out of the package list.
"""

from setuptools import find_namespace_packages, find_packages, setup

CODE = find_packages(include=["high_layer*", "low_layer*", "sims*"])
DATA = find_namespace_packages(include=["sims.data*"])
ASSETS = ["low_layer.assets", *(f"low_layer.assets.{p}" for p in find_namespace_packages(where="assets"))]

setup(packages=[*CODE, *DATA, *ASSETS])
