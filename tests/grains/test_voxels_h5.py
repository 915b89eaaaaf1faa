"""HDF5 round trips of the voxel image and of the mapped grains."""

import h5py
import numpy as np
import pytest

from sedflow.grains import Stretch, Trigonometric, map_grains, void_indicator
from sedflow.io.voxels_h5 import load_grains, load_voxels, save_grains, save_voxels


def test_voxel_image_round_trip(small_bed, tmp_path):
    g = map_grains(small_bed, [Stretch(1, 1, 1.2), Trigonometric()], seed=4)
    im = void_indicator(g, voxels_per_radius=4, region="box", supersample=2,
                        return_solid_fraction=True)
    path = save_voxels(im, tmp_path / "img.h5")
    back = load_voxels(path)
    assert np.array_equal(back.alpha, im.alpha) and back.alpha.dtype == np.uint8
    assert np.array_equal(back.solid_fraction, im.solid_fraction)
    assert back.voxel_size == im.voxel_size and back.origin == im.origin
    assert back.periodic == im.periodic and back.region == im.region
    assert list(back.mappings) == list(im.mappings)
    assert back.provenance["supersample"] == 2
    with h5py.File(path) as f:
        ds = f["voxels/alpha"]
        assert ds.compression == "gzip" and ds.chunks is not None
        assert f["voxels"].attrs["format"] == "sedflow.voxels/1"
        assert "numpy_version" in f["voxels"].attrs and "config" in f["voxels"].attrs


def test_wall_links_round_trip_with_tunnel_flags(small_bed, tmp_path):
    from sedflow.grains import wall_distances
    from sedflow.io.voxels_h5 import load_walls

    g = map_grains(small_bed, [])
    im = void_indicator(g, voxels_per_radius=4, region="interior")
    for tunnels in (True, False):
        w = wall_distances(g, im, tunnels=tunnels)
        back = load_walls(save_voxels(im, tmp_path / f"w{tunnels}.h5", walls=w))
        for name in ("node", "direction", "q", "tunnel"):
            assert np.array_equal(getattr(back, name), getattr(w, name)), name
        assert back.boundary == w.boundary
    # a file written before tunnel links: the flag is None, which the pipeline recomputes
    with h5py.File(tmp_path / "wTrue.h5", "a") as f:
        del f["voxels/walls/tunnel"]
    assert load_walls(tmp_path / "wTrue.h5").tunnel is None
    assert w.n_tunnel == 0 and wall_distances(g, im).n_tunnel > 0


def test_grains_round_trip(small_bed, tmp_path):
    g = map_grains(small_bed, [Trigonometric(), Stretch(1.1, 1.1, 1.0)], seed=9)
    back = load_grains(save_grains(g, tmp_path / "grains.h5"))
    for name in ("centres", "radii", "scale", "trig_c", "trig_omega", "trig_a", "trig_phase"):
        assert np.array_equal(getattr(back, name), getattr(g, name)), name
    assert back.chain == g.chain and back.seed == 9 and back.interior_lo == g.interior_lo
    a = void_indicator(g, voxels_per_radius=3).alpha
    b = void_indicator(back, voxels_per_radius=3).alpha
    assert np.array_equal(a, b)


def test_wrong_file_raises(small_bed, tmp_path):
    from sedflow.io.hdf5 import save_packing

    p = save_packing(small_bed, tmp_path / "packing.h5")
    with pytest.raises(ValueError, match="expected a sedflow voxel image .* holds sedflow.packing"):
        load_voxels(p)
    with pytest.raises(ValueError, match="expected a sedflow grains file .* holds sedflow.packing"):
        load_grains(p)
