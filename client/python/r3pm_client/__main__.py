"""python3 -m r3pm_client --server HOST:PORT register --cad ID SCAN [--json] | list | info"""

import sys

from .cli import main

sys.exit(main())
