"""pytest configuration: the helpers live in ``testdata.py`` (on the path via pyproject)."""
