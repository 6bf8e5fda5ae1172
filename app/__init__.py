"""vcreature: a physically simulated creature that notices what people do."""

__version__ = "0.1.0"
