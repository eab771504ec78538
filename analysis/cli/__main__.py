"""``python -m pistones.analysis.cli``: the same command line as ``pistones``."""
import sys

from pistones.analysis.cli.main import main

sys.exit(main())
