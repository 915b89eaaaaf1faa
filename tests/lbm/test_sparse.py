import numpy as np

from sedflow.lbm import sparse
from sedflow.lbm.lattice import OPP, C, Q


def _image(seed=3, shape=(5, 4, 6)):
    rng = np.random.default_rng(seed)
    return (rng.random(shape) < 0.6).astype(np.uint8)


def test_pull_table_matches_brute_force():
    dom = _image()
    nodes = sparse.pore_nodes(dom)
    n = len(nodes)
    t = sparse.pull_table(dom, nodes)
    assert t.shape == (Q, n) and t.dtype == np.int32
    where = {int(k): i for i, k in enumerate(nodes)}
    shape = np.array(dom.shape)
    for i, k in enumerate(nodes):
        x = np.array(np.unravel_index(k, dom.shape))
        for q in range(Q):
            src = (x - C[q]) % shape
            if dom[tuple(src)]:
                expect = q * n + where[int(np.ravel_multi_index(src, dom.shape))]
            else:
                expect = OPP[q] * n + i  # halfway bounce-back: own opposite population
            assert t[q, i] == expect


def test_aa_addresses_are_slot_swapped_pull_table():
    dom = _image(5)
    nodes = sparse.pore_nodes(dom)
    n = len(nodes)
    t = sparse.pull_table(dom, nodes).astype(np.int64)
    aa = sparse.aa_addresses(dom, nodes)
    assert aa.shape == (Q - 1, n) and aa.dtype == np.uint32
    expect = OPP[t[1:] // n] * n + t[1:] % n
    assert np.array_equal(aa.astype(np.int64), expect)
    # every address is used exactly once per step (race-free in-place update)
    allr = np.concatenate([np.arange(n), aa.ravel().astype(np.int64)])
    assert np.array_equal(np.sort(allr), np.arange(Q * n))


def test_prepare_domain_mirror_and_walls():
    a = _image(7)
    dom, note = sparse.prepare_domain(a, ("periodic", "walls", "mirror"))
    assert dom.shape == (5, 5, 12)
    assert np.array_equal(dom[:, :4, :6], a)
    assert np.array_equal(dom[:, :4, 6:], a[:, :, ::-1])
    assert not dom[:, 4, :].any()
    assert "mirrored" in note and "walls" in note and "periodic" in note


def test_percolation_mask():
    a = np.ones((6, 6, 6), dtype=np.uint8)
    a[:, :, 3] = 0  # a grain layer normal to z
    assert not sparse.percolating_mask(a, 2, [0, 1]).any()
    m = sparse.percolating_mask(a, 0, [0, 1])
    assert m[a == 1].all() and not m[a == 0].any()
    # a tube that only connects the z faces through the lateral periodic wrap
    b = np.zeros((4, 4, 4), dtype=np.uint8)
    b[0, 1, 0:2] = 1
    b[3, 1, 1:4] = 1
    assert not sparse.percolating_mask(b, 2, []).any()
    assert sparse.percolating_mask(b, 2, [0]).sum() == 5


def test_inscribed_radius_bound_channel():
    a = np.ones((1, 12, 1), dtype=np.uint8)
    a[:, 0, :] = 0
    a[:, -1, :] = 0  # 10 fluid nodes: half-width 5
    assert 4.5 <= sparse.inscribed_radius_bound(a) <= 5.5


def test_address_table_stays_32_bit_while_every_entry_fits():
    """Entries are q n + i < 19 n: uint32 holds them up to n = floor((2**32 - 1) / 19)
    (226 M nodes), the 4-byte table then saves 72 B per node against uint64 (issue 23,
    item 4; before, the table switched at 19 n >= 2**31, half that)."""
    from sedflow.lbm.memory import bytes_per_node

    last = (2**32 - 1) // Q  # the largest entry, 19 n - 1, is 2**32 - 1 or less
    assert (Q * last - 1) <= np.iinfo(np.uint32).max < Q * (last + 1) - 1
    assert sparse.address_dtype(last) == np.uint32
    assert sparse.address_dtype(last + 1) == np.uint64
    assert sparse.address_dtype(150_000_000) == np.uint32  # 19 n = 2.85e9 > 2**31
    # the estimate follows the table: 18 entries of 4 B at 150 M nodes, of 8 B above the limit
    assert bytes_per_node(last + 1, "float32") - bytes_per_node(last, "float32") == 18 * 4
