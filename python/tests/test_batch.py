"""The batched functions give what the loop of single calls gives, row by row."""

import threading

import numpy as np
import pytest

import planar


@pytest.fixture(params=["triple_pendulum", "sagittal_biped", "revolute_chain"])
def model(request):
    if request.param == "revolute_chain":
        return planar.models.revolute_chain(12)
    return getattr(planar.models, request.param)()


def states(model, rng, rows=37):
    return rng.normal(size=(3, rows, model.nq))


def test_aba_batch_equals_loop(model, rng):
    q, qd, tau = states(model, rng)
    data = model.data()
    out = planar.aba_batch(model, q, qd, tau)
    assert out.shape == q.shape and out.dtype == np.float64
    expected = np.array([planar.aba(model, data, *row) for row in zip(q, qd, tau)])
    np.testing.assert_array_equal(out, expected)


def test_rnea_batch_equals_loop(model, rng):
    q, qd, qdd = states(model, rng)
    data = model.data()
    expected = np.array([planar.rnea(model, data, *row) for row in zip(q, qd, qdd)])
    np.testing.assert_array_equal(planar.rnea_batch(model, q, qd, qdd), expected)


def test_crba_batch_equals_loop(model, rng):
    q, _, _ = states(model, rng)
    data = model.data()
    out = planar.crba_batch(model, q)
    assert out.shape == (len(q), model.nq, model.nq)
    np.testing.assert_array_equal(out, np.array([planar.crba(model, data, row) for row in q]))


def test_batch_of_non_contiguous_rows(rng):
    model = planar.models.triple_pendulum()
    q, qd, tau = states(model, rng, rows=10)
    fortran = np.asfortranarray(q)
    every_other = np.repeat(qd, 2, axis=0)[::2]
    assert not fortran.flags.c_contiguous and not every_other.flags.c_contiguous
    np.testing.assert_array_equal(planar.aba_batch(model, fortran, every_other, tau),
                                  planar.aba_batch(model, q, qd, tau))


def test_empty_batch():
    model = planar.models.triple_pendulum()
    assert planar.aba_batch(model, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3))).shape == (0, 3)
    assert planar.crba_batch(model, np.zeros((0, 3))).shape == (0, 3, 3)


def test_batches_from_python_threads_agree(rng):
    """The batch releases the GIL: several Python threads run batches at once, each exactly."""
    model = planar.models.sagittal_biped()
    q, qd, tau = states(model, rng, rows=500)
    expected = planar.aba_batch(model, q, qd, tau)
    results = [None] * 4

    def work(k):
        results[k] = planar.aba_batch(model, q, qd, tau)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        np.testing.assert_array_equal(r, expected)
