"""Regenerate the procedural scenes in this folder: ``python scenes/generate.py``."""

from pathlib import Path

from delegate.scenes import write_all

if __name__ == "__main__":
    for path in write_all(Path(__file__).resolve().parent):
        print(path)
