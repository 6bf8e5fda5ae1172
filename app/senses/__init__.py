"""The creature's senses: vision (Eq. 1, 3) and touch (Eq. 2), read from a WorldState, and the
registry that lists them (`registry.py`; what every sense gives: `items.py`)."""
