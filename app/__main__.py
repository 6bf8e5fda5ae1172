"""`python -m app` is `vcreature`."""

import sys

if __name__ == "__main__":  # a spawned child importing this module must not run the command line
    from app.entry.cli import main

    sys.exit(main())
