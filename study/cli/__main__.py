"""``python -m study.cli``: the ``study`` command."""

import sys

from study.cli.app import main

if __name__ == "__main__":  # (not when a walk over the package's modules imports it)
    sys.exit(main())
