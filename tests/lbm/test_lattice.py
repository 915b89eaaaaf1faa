import numpy as np

from sedflow.lbm.lattice import CS2, OPP, C, Q, W


def test_weights_sum_to_one():
    assert Q == 19
    assert abs(W.sum() - 1.0) < 1e-15


def test_moments():
    # first moment zero, second moment c_s^2 delta_ij, third moment zero, fourth isotropic
    assert np.allclose(W @ C, 0.0, atol=1e-15)
    m2 = np.einsum("q,qi,qj->ij", W, C, C)
    assert np.allclose(m2, CS2 * np.eye(3), atol=1e-15)
    m3 = np.einsum("q,qi,qj,qk->ijk", W, C, C, C)
    assert np.allclose(m3, 0.0, atol=1e-15)
    m4 = np.einsum("q,qi,qj,qk,ql->ijkl", W, C, C, C, C)
    d = np.eye(3)
    iso = CS2**2 * (
        np.einsum("ij,kl->ijkl", d, d)
        + np.einsum("ik,jl->ijkl", d, d)
        + np.einsum("il,jk->ijkl", d, d)
    )
    assert np.allclose(m4, iso, atol=1e-15)


def test_opposite_table_and_kernel_order():
    assert np.array_equal(C[OPP], -C)
    assert np.array_equal(OPP[OPP], np.arange(Q))
    # the unrolled kernels assume rest first, then opposite pairs (2p - 1, 2p)
    assert np.array_equal(C[0], [0, 0, 0])
    for p in range(1, 10):
        assert OPP[2 * p - 1] == 2 * p
    assert np.array_equal(
        C[1:7], [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    )
    assert np.array_equal(
        C[[7, 9, 11, 13, 15, 17]],
        [[1, 1, 0], [1, -1, 0], [1, 0, 1], [1, 0, -1], [0, 1, 1], [0, 1, -1]],
    )
