"""Leg geometry, the stance rule and the support margin."""

import math

import pytest

from npod.snn.balance import Geometry, support_margin, track
from npod.snn.gaits import LEGS


def test_margin_of_simple_polygons():
    square = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
    assert support_margin(square) == pytest.approx(1.0)
    assert support_margin(square, com=(0.5, 0)) == pytest.approx(0.5)
    assert support_margin(square, com=(3, 0)) == pytest.approx(-2.0)
    assert support_margin([(-1, 0), (1, 0)]) == pytest.approx(0.0)
    assert support_margin([(-1, 1), (1, 1)]) == pytest.approx(-1.0)
    assert support_margin([]) == -math.inf


def test_geometry_is_symmetric_and_the_body_is_89_by_90():
    g = Geometry()
    assert g.hip("FR") == (44.5, 45.0) and g.hip("BL") == (-44.5, -45.0)
    for leg in ("F", "M", "B"):
        (xr, yr), (xl, yl) = g.foot(leg + "R"), g.foot(leg + "L")
        assert xr == pytest.approx(-xl) and yr == pytest.approx(yl)
    assert g.foot("MR", "FW")[1] > 0 > g.foot("MR", "BW")[1]
    with pytest.raises(ValueError, match="reach"):
        Geometry(reach=0)


def test_stance_rule_follows_the_femur():
    femur = LEGS["FR"][1]
    spikes = {femur: [3], femur + 12: [4]}
    tr = track(spikes, 8)
    assert [("FR" in lifted) for lifted in tr.lifted] == \
        [False, False, False, True, True, False, False, False]
    assert tr.stable


def test_lifting_a_side_falls():
    # FR, MR and BR up together: only the left feet are down.
    spikes = {}
    for leg in ("FR", "MR", "BR"):
        f = LEGS[leg][1]
        spikes[f], spikes[f + 12] = [2], [3]
    tr = track(spikes, 6)
    assert not tr.stable and tr.margin[2] < 0 and tr.worst_tick in (2, 3)
