"""python3 -m r3pm_client --server HOST:PORT register --cad ID SCAN [--inspect] [--json] |
identify SCAN [--candidates A,B] [--json] | list | info"""

import sys

from .cli import main

sys.exit(main())
