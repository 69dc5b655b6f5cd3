"""The parallel and serial inference kernels are cached separately.

numba keys a cache index by the function's name and first source line, not by its
``parallel`` option, so one Python function compiled twice (serial and parallel) would
load whichever twin was saved last.  The kernels are separate functions, each with its
own index file.
"""

from __future__ import annotations

import numba.core.registry

from xbar.snn import kernels as K


def _cached_kernels():
    return {
        name: f
        for name, f in vars(K).items()
        if isinstance(f, numba.core.registry.CPUDispatcher)
        and f._cache is not None
        and f.__module__ == K.__name__
    }


def test_parallel_and_serial_inference_are_separate_cached_functions():
    assert K.infer_batch.targetoptions.get("parallel") is True
    assert not K.infer_serial.targetoptions.get("parallel")
    assert K.infer_batch.py_func is not K.infer_serial.py_func


def test_every_cached_kernel_has_its_own_index_file():
    kernels = _cached_kernels()
    assert {"infer_batch", "infer_serial", "run_image", "rest"} <= set(kernels)
    paths = {name: f._cache._cache_file._index_path for name, f in kernels.items()}
    assert len(set(paths.values())) == len(paths), paths
