"""`python -m app.study COMMAND ...`: the study commands without the rest of the CLI."""

import sys

from app.entry.study_commands import main

sys.exit(main())
