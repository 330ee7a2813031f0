"""Data shipped with tyreroad: the bundled road (``roads/``), read through importlib.resources."""
