"""`python -m wsnsim.config [PATH]`: write the config reference (default docs/config.md)."""

import sys

from wsnsim.config.reference import write_config_reference

write_config_reference(sys.argv[1] if len(sys.argv) > 1 else "docs/config.md")
