"""K2GenError survives the trip back from a worker process (multiprocessing, Dask)."""

from __future__ import annotations

import pickle
from concurrent.futures import ProcessPoolExecutor

import pytest

from k2gen.errors import K2GenError, RefusedFitError


def _refuse(value: float) -> None:
    raise K2GenError("gamma", "0 < gamma <= 1", value)


@pytest.mark.parametrize("error", [K2GenError("gamma", "0 < gamma <= 1", 0.0),
                                   RefusedFitError("region[0] time constant", "<= 1 s", 5.0)])
def test_a_pickled_error_keeps_its_type_fields_and_message(error: K2GenError) -> None:
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error)
    assert (back.field, back.allowed, back.got) == (error.field, error.allowed, error.got)
    assert str(back) == str(error)


def test_an_error_raised_in_a_worker_process_reaches_the_caller() -> None:
    # before __reduce__, the pool's result thread failed to rebuild it and the call hung
    with ProcessPoolExecutor(1) as pool:
        future = pool.submit(_refuse, 0.0)
        with pytest.raises(K2GenError, match="gamma = 0.0 is invalid"):
            future.result(timeout=60)
