#!/usr/bin/python3
"""Runs the command line of the package r3pm_client/ beside this file from a source
checkout: `r3pm_client.py ARGS` is `python3 -m r3pm_client ARGS` (see README.md).

Importing `r3pm_client` with this folder on sys.path gets the package, not this
file: a package directory comes before a module of the same name."""

import sys

from r3pm_client.cli import main

if __name__ == "__main__":
    sys.exit(main())
