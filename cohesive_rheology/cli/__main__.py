"""``python -m cohesive_rheology.cli``: the ``cohesive-rheology`` command."""

import sys

from . import main

sys.exit(main())
