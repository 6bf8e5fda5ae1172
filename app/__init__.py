"""vcreature: a physically simulated creature that notices what people do."""

from app.arithmetic import pin_numpy_kernels

pin_numpy_kernels()  # before anything imports numpy: the same run on every x86-64 machine

__version__ = "0.1.0"
