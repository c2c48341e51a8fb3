"""The ament_python convention: the package passes ament_pep257 with its default configuration."""
from pathlib import Path

from ament_pep257.main import main

REPO = Path(__file__).resolve().parents[1]
CHECKED = ('flexbeam_sim', 'test', 'launch')


def test_pep257():
    rc = main(argv=[str(REPO / path) for path in CHECKED])
    assert rc == 0, 'docstring style errors: see the output above'
