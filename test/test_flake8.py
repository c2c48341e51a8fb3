"""The ament_python convention: the package passes ament_flake8 with its default configuration."""
from pathlib import Path

from ament_flake8.main import main_with_errors

REPO = Path(__file__).resolve().parents[1]
CHECKED = ('flexbeam_sim', 'test', 'launch', 'setup.py')


def test_flake8():
    rc, errors = main_with_errors(argv=[str(REPO / path) for path in CHECKED])
    assert rc == 0, f'{len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
