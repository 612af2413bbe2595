"""affexp's Hydra configs, importable as ``affexp.conf`` so Hydra finds them as ``pkg://affexp.conf``."""
