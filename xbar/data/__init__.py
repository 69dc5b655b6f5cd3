"""Image data sets for the spiking network.

The embedded default is scikit-learn's 8x8 handwritten digits (1,797 samples,
pixels 0-16, shipped inside the package in ``digits.npz``); MNIST is read from
IDX files in a folder (:mod:`xbar.data.idx`) and can be downloaded with a
checksum check (:mod:`xbar.data.fetch`).  :func:`load_dataset` turns a
``--data`` specification (``digits`` or ``mnist:DIR``) into a :class:`Dataset`.
"""

from xbar.data.datasets import Dataset, load_dataset, load_digits, load_mnist
from xbar.data.idx import read_idx

__all__ = ["Dataset", "load_dataset", "load_digits", "load_mnist", "read_idx"]
