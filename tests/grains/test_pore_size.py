"""Local thickness against shapes whose inscribed balls are known."""

import numpy as np
import pytest

from sedflow.grains.pore_size import local_thickness, pore_size_distribution
from sedflow.grains.voxelize import VoxelImage


def test_slit_has_its_width_everywhere_also_across_a_periodic_face():
    a = np.zeros((16, 16, 20), np.uint8)
    a[:, :, 5:15] = 1  # slit of 10 voxels between two grain layers, periodic in x, y
    lt = local_thickness(a, (True, True, False))
    assert np.all(lt[a == 1] == 10.0) and np.all(lt[a == 0] == 0)
    b = np.zeros((20, 16, 16), np.uint8)  # the same slit along x, split by the periodic face
    b[:5] = 1
    b[15:] = 1
    lt = local_thickness(b, (True, True, True))
    assert np.all(lt[b == 1] == 10.0)
    # without periodicity the split halves are two 5-voxel slits against a reflected face
    # (the mirror boundary doubles each): 10 as well
    assert np.all(local_thickness(b, (False, True, True))[b == 1] == 10.0)


@pytest.mark.parametrize("R", [5.0, 8.0])
def test_spherical_pore_is_its_diameter_within_the_voxel_centre_rule(R):
    """A ball-shaped pore of radius R: every voxel gets one diameter, the largest ball that the
    voxel-centre distances admit, 2R - 2 (the centres of the nearest grain voxels sit half a
    voxel to one voxel outside the pore's surface); the outer shell may get less."""
    n = 40
    i = np.indices((n, n, n)) + 0.5 - n / 2
    a = (np.sqrt((i**2).sum(0)) <= R).astype(np.uint8)
    v = local_thickness(a)[a == 1]
    assert np.median(v) == 2 * R - 2
    # measured: 74 % (R = 5) and 85 % (R = 8) of the pore volume at 2R - 2, none above
    assert v.max() == 2 * R - 2 and np.mean(v >= 2 * R - 2) > (0.7 if R < 6 else 0.8)


def test_distribution_is_pore_volume_weighted():
    a = np.zeros((32, 32, 24), np.uint8)
    a[:, :, 2:10] = 1  # 8-voxel slit
    a[:, :, 14:18] = 1  # 4-voxel slit: a third of the pore volume
    img = VoxelImage(alpha=a, voxel_size=1e-4, origin=(0, 0, 0), region="box",
                     periodic=(True, True, False))
    p = pore_size_distribution(img)
    assert p["d10_m"] == pytest.approx(4e-4) and p["d50_m"] == pytest.approx(8e-4)
    assert p["mean_diameter_m"] == pytest.approx((8 * 8e-4 + 4 * 4e-4) / 12)
    assert sum(p["volume_fraction"]) == pytest.approx(1.0)
