"""`python -m wsnsim.results [PATH]`: write docs/outputs.md (or PATH) from the declaration."""

import sys

from wsnsim.results.reference import write_output_reference

write_output_reference(sys.argv[1] if len(sys.argv) > 1 else "docs/outputs.md")
