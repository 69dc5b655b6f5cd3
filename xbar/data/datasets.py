"""Data sets as plain arrays, and the ``--data`` specification.

A :class:`Dataset` holds images as a ``(n, n_pixels)`` float array in the
data set's own intensity units (0-16 for the 8x8 digits, 0-255 for MNIST) plus
the intensity maximum, so the network can scale its input-dependent defaults
(see ``docs/network.md``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from xbar.data.idx import read_idx
from xbar.errors import DataError

_DIGITS_FILE = Path(__file__).resolve().parent / "digits.npz"

#: File names looked for in an MNIST folder, by part, gzip first.
MNIST_FILES: dict[str, tuple[str, str]] = {
    "test": ("t10k-images-idx3-ubyte", "t10k-labels-idx1-ubyte"),
    "train": ("train-images-idx3-ubyte", "train-labels-idx1-ubyte"),
}


@dataclass(frozen=True)
class Dataset:
    """Labelled images, flattened.

    Attributes
    ----------
    name
        ``"digits"`` or ``"mnist"``.
    images
        ``(n, n_pixels)`` float64 array of intensities in ``[0, max_intensity]``.
    labels
        ``(n,)`` int64 array of class labels.
    shape
        ``(height, width)`` of one image.
    max_intensity
        The intensity a fully "on" pixel has (16 for digits, 255 for MNIST).
    """

    name: str
    images: np.ndarray
    labels: np.ndarray
    shape: tuple[int, int]
    max_intensity: float

    @property
    def mean_fill(self) -> float:
        """Mean intensity as a fraction of ``max_intensity`` (MNIST: 0.1325)."""
        return float(self.images.mean() / self.max_intensity)

    @property
    def n_pixels(self) -> int:
        """Number of pixels (network inputs) of one image."""
        return int(self.images.shape[1])

    def __len__(self) -> int:
        return int(self.images.shape[0])

    def subset(self, index: np.ndarray) -> Dataset:
        """A data set of the images at ``index`` (in that order)."""
        index = np.asarray(index)
        return Dataset(
            self.name, self.images[index], self.labels[index], self.shape, self.max_intensity
        )


def load_digits() -> Dataset:
    """The embedded 8x8 digits of scikit-learn (1,797 images, pixels 0-16).

    Extracted once from ``sklearn.datasets.load_digits`` (UCI optical
    recognition of handwritten digits, test part) and shipped as
    ``xbar/data/digits.npz``; scikit-learn is not needed at run time.

    Returns
    -------
    Dataset
        ``(1797, 64)`` images (pixels 0-16) and their labels.
    """
    with np.load(_DIGITS_FILE) as z:
        images = z["images"].reshape(len(z["labels"]), -1).astype(np.float64)
        labels = z["labels"].astype(np.int64)
    return Dataset("digits", images, labels, (8, 8), 16.0)


def _find(folder: Path, stem: str) -> Path | None:
    for name in (stem + ".gz", stem):
        if (folder / name).is_file():
            return folder / name
    return None


def load_mnist(folder: str | Path, *, part: str = "auto") -> Dataset:
    """MNIST images from the IDX files in ``folder`` (gzip or plain).

    Parameters
    ----------
    folder
        Folder holding ``t10k-images-idx3-ubyte[.gz]`` and its labels, and/or
        the ``train-`` pair.
    part
        ``"test"``, ``"train"``, ``"all"`` (train then test) or ``"auto"``
        (all that is present, train first).

    Returns
    -------
    Dataset
        ``(n, 784)`` images (pixels 0-255) and their labels.

    Raises
    ------
    DataError
        If the folder or the requested files are missing, or images and labels
        disagree in count.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise DataError("MNIST folder not found", source=folder)
    if part not in ("auto", "all", "train", "test"):
        raise DataError("part must be one of auto, all, train, test", field="part", value=part)
    wanted = ["train", "test"] if part in ("auto", "all") else [part]
    images, labels = [], []
    for p in wanted:
        img_path, lab_path = (_find(folder, s) for s in MNIST_FILES[p])
        if img_path is None or lab_path is None:
            if part == "auto":
                continue
            raise DataError(
                f"missing MNIST {p} files {MNIST_FILES[p][0]}[.gz] / {MNIST_FILES[p][1]}[.gz]",
                source=folder,
            )
        img = read_idx(img_path)
        lab = read_idx(lab_path)
        if img.ndim != 3 or lab.ndim != 1 or img.shape[0] != lab.shape[0]:
            raise DataError(
                f"images {img.shape} and labels {lab.shape} do not match", source=img_path
            )
        images.append(img.reshape(img.shape[0], -1).astype(np.float64))
        labels.append(lab.astype(np.int64))
        shape = (int(img.shape[1]), int(img.shape[2]))
    if not images:
        raise DataError("no MNIST IDX files (t10k-*/train-*) in folder", source=folder)
    return Dataset("mnist", np.concatenate(images), np.concatenate(labels), shape, 255.0)


def load_dataset(spec: str) -> Dataset:
    """Load a data set from a ``--data`` specification.

    Parameters
    ----------
    spec
        ``"digits"`` (embedded) or ``"mnist:DIR"`` (IDX files in ``DIR``).
        A relative ``DIR`` is taken from the current directory.

    Returns
    -------
    Dataset
        Images ``(n, pixels)`` and labels ``(n,)``.

    Raises
    ------
    DataError
        For an unknown specification or unreadable files.
    """
    if spec == "digits":
        return load_digits()
    if spec.startswith("mnist:") and len(spec) > len("mnist:"):
        return load_mnist(spec[len("mnist:") :])
    raise DataError(
        "unknown data set; use 'digits' or 'mnist:DIR' (DIR holding the MNIST IDX files)",
        field="data",
        value=spec,
    )
