"""Plan, drive and record one scenario: python scripts/run_scenario.py scenarios/s2.yaml [options].

Thin wrapper around the installed package's CLI (the same as the `gaplan-run` command).
"""

import sys

from gaplan_mj.cli import main

if __name__ == "__main__":
    sys.exit(main())
