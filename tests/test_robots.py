"""The reference arms' builder and perturbed copies of URDF models."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import erd_arm

from hybridnn import ConfigurationError, perturb_urdf, perturbed, planar_chain, two_link_planar
from hybridnn.model.arms import (
    THREE_LINK_LENGTHS,
    THREE_LINK_MASSES,
    planar_chain_urdf,
    robots_dir,
    two_link_planar_urdf,
)


def test_shipped_two_link_equals_builder() -> None:
    """The shipped two-link URDF is exactly what the builder writes with the paper's numbers."""
    assert (robots_dir() / "two_link_planar.urdf").read_text() == two_link_planar_urdf()


def test_shipped_three_link_equals_builder() -> None:
    """The shipped three-link URDF is what the builder writes."""
    text = planar_chain_urdf(THREE_LINK_MASSES, THREE_LINK_LENGTHS, name="three_link_planar")
    assert (robots_dir() / "three_link_planar.urdf").read_text() == text


def test_perturbed_scales_mass_matrix(two_link) -> None:
    """Scaling all masses by 1.3 scales M and G by 1.3 and leaves J unchanged."""
    heavy = perturbed(two_link, mass_scale=1.3)
    q, v = np.array([0.2, 0.7]), np.array([0.3, 0.1])
    a, b = two_link.terms(q, v), heavy.terms(q, v)
    np.testing.assert_allclose(b.M, 1.3 * a.M, rtol=1e-12)
    np.testing.assert_allclose(b.G, 1.3 * a.G, rtol=1e-12)
    np.testing.assert_allclose(b.J, a.J)


def test_perturbed_per_link() -> None:
    """A per-link factor scales that link only: G2 follows m2 alone."""
    xml = perturb_urdf(two_link_planar_urdf(), link_scales={"link2": 2.0})
    r = two_link_planar().with_urdf(xml)
    ref = two_link_planar()
    q = np.array([0.0, 0.0])
    assert r.terms(q, [0, 0]).G[1] == pytest.approx(2 * ref.terms(q, [0, 0]).G[1])


def test_perturbed_panda_keeps_dimensions() -> None:
    """A perturbed panda keeps its frame, locked fingers and 7 joints; M scales by 0.7."""
    panda = erd_arm("panda")
    light = perturbed(panda, mass_scale=0.7)
    assert light.nv == 7 and light.frame == panda.frame
    q = panda.reference_configuration
    ratio = light.terms(q, np.zeros(7)).G / panda.terms(q, np.zeros(7)).G
    np.testing.assert_allclose(ratio[np.abs(panda.terms(q, np.zeros(7)).G) > 1e-6], 0.7, rtol=1e-9)


def test_perturb_rejects_bad_scale_and_link() -> None:
    """Non-positive factors and unknown links are refused with the allowed values."""
    with pytest.raises(ConfigurationError, match="mass_scale must be finite and > 0"):
        perturb_urdf(two_link_planar_urdf(), mass_scale=0.0)
    with pytest.raises(ConfigurationError, match="no link 'link9'.*link1"):
        perturb_urdf(two_link_planar_urdf(), link_scales={"link9": 1.1})


def test_planar_chain_sizes() -> None:
    """A generated chain of n links has n joints and its tip at the total length."""
    r = planar_chain(5)
    assert r.nv == 5
    np.testing.assert_allclose(r.terms(np.zeros(5), np.zeros(5)).x, [0.9, 0.0], atol=1e-12)
    with pytest.raises(ConfigurationError):
        planar_chain_urdf([1.0], [1.0, 2.0])


def test_shipped_incorrect_model_equals_builder() -> None:
    """The shipped incorrect-dynamics URDF is the builder's output with the paper's numbers."""
    from hybridnn.model.arms import PAPER_INCORRECT_LENGTHS, PAPER_INCORRECT_MASSES

    text = two_link_planar_urdf(*PAPER_INCORRECT_MASSES, *PAPER_INCORRECT_LENGTHS)
    assert (robots_dir() / "two_link_planar_incorrect.urdf").read_text() == text
