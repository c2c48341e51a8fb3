"""Entry point of `python -m flexbeam_sim.sensitivity` (see flexbeam_sim.tools.sensitivity)."""
import sys

from flexbeam_sim.tools.sensitivity import main

if __name__ == '__main__':
    sys.exit(main())
