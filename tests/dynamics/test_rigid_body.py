"""Mass properties checked against direct quadrature of a uniform density (2.1)-(2.4).

Each shape is integrated with tensor-product Gauss-Legendre rules in coordinates where it
is a box (Cartesian, cylindrical or spherical, scaled per axis); the integrands are then
polynomials or smooth trigonometric functions, so the rules are accurate to ~1e-14.
"""

import numpy as np
import pytest

from dynamics import quaternion as qn
from dynamics import rigid_body as rb

RTOL = 1e-12


def _gauss(lo: float, hi: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (hi - lo) * x + 0.5 * (hi + lo), 0.5 * (hi - lo) * w


def _tensor(*rules: tuple[np.ndarray, np.ndarray]) -> tuple[list[np.ndarray], np.ndarray]:
    nodes = np.meshgrid(*(r[0] for r in rules), indexing="ij")
    weights = np.prod(np.meshgrid(*(r[1] for r in rules), indexing="ij"), axis=0)
    return [n.ravel() for n in nodes], weights.ravel()


def quadrature(shape) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 3) and volume weights (N,) of a Gauss rule over the solid shape."""
    if isinstance(shape, rb.Prism):
        (x, y, z), w = _tensor(*(_gauss(-d / 2, d / 2, 4) for d in (shape.a, shape.b, shape.c)))
        return np.stack([x, y, z], axis=1), w
    if isinstance(shape, (rb.Cylinder, rb.EllipticalCylinder)):
        length = shape.length
        ry, rz = (shape.radius, shape.radius) if isinstance(shape, rb.Cylinder) else (shape.ry, shape.rz)
        rules = _gauss(-length / 2, length / 2, 4), _gauss(0, 1, 6), _gauss(0, 2 * np.pi, 24)
        (x, s, phi), w = _tensor(*rules)
        points = np.stack([x, ry * s * np.cos(phi), rz * s * np.sin(phi)], axis=1)
        return points, w * ry * rz * s
    radii = (shape.radius,) * 3 if isinstance(shape, rb.Sphere) else (shape.rx, shape.ry, shape.rz)
    (rho, theta, phi), w = _tensor(_gauss(0, 1, 6), _gauss(0, np.pi, 24), _gauss(0, 2 * np.pi, 24))
    unit = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], axis=1)
    return rho[:, None] * unit * np.array(radii), w * np.prod(radii) * rho**2 * np.sin(theta)


def second_moment(points: np.ndarray, masses: np.ndarray, about: np.ndarray) -> np.ndarray:
    """(2.4) about an arbitrary point for point masses: sum m (||r||^2 E - r r^T)."""
    r = points - about
    per_point = np.einsum("ni,ni->n", r, r)[:, None, None] * np.eye(3) - r[:, :, None] * r[:, None, :]
    return np.einsum("n,nij->ij", masses, per_point)


def integrate(points: np.ndarray, masses: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (2.1), centre of mass (2.2) and inertia about it (2.4) of weighted points."""
    mass = masses.sum()
    com = masses @ points / mass
    return mass, com, second_moment(points, masses, com)


def _rotation(seed: int) -> np.ndarray:
    q = np.random.default_rng(seed).standard_normal(4)
    return qn.rotation_matrix(q / np.linalg.norm(q))


SHAPES = [
    rb.Prism(0.3, 0.7, 0.45),
    rb.Cylinder(length=0.42, radius=0.06),
    rb.EllipticalCylinder(length=0.5, ry=0.16, rz=0.09),
    rb.Sphere(radius=0.11),
    rb.Ellipsoid(0.25, 0.12, 0.07),
]
MASS = 3.7


def _uniform(shape) -> tuple[np.ndarray, np.ndarray]:
    points, volumes = quadrature(shape)
    return points, volumes * (MASS / volumes.sum())


def _assert_tensor(actual: np.ndarray, expected: np.ndarray) -> None:
    np.testing.assert_allclose(actual, expected, rtol=0, atol=RTOL * np.abs(expected).max())


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: type(s).__name__)
def test_volume_mass_com_and_inertia_match_integration(shape):
    points, volumes = quadrature(shape)
    assert shape.volume == pytest.approx(volumes.sum(), rel=RTOL)
    mass, com, inertia = integrate(points, volumes * (MASS / shape.volume))
    mp = shape.mass_properties(MASS)
    assert mp.mass == pytest.approx(mass, rel=RTOL)
    np.testing.assert_allclose(mp.com, com, rtol=0, atol=1e-14)
    _assert_tensor(mp.inertia, inertia)


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: type(s).__name__)
def test_parallel_axes_matches_integration_about_offset_point(shape):
    points, masses = _uniform(shape)
    point = np.array([0.31, -0.22, 0.57])
    expected = second_moment(points, masses, point)
    mp = shape.mass_properties(MASS)
    _assert_tensor(rb.parallel_axes(mp.inertia, mp.mass, mp.com, point), expected)
    _assert_tensor(mp.inertia_about(point), expected)


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: type(s).__name__)
def test_world_inertia_matches_integration_of_rotated_body(shape):
    points, masses = _uniform(shape)
    rotation, translation = _rotation(17), np.array([1.2, -0.4, 0.9])
    mass, com, inertia = integrate(points @ rotation.T + translation, masses)
    mp = shape.mass_properties(MASS)
    _assert_tensor(rb.world_inertia(rotation, mp.inertia), inertia)
    moved = mp.transformed(rotation, translation)
    np.testing.assert_allclose(moved.com, com, rtol=0, atol=1e-13)
    _assert_tensor(moved.inertia, inertia)
    if not isinstance(shape, rb.Sphere):  # the rotation matters (a ball is isotropic)
        assert not np.allclose(inertia, np.diag(np.diag(inertia)))


def test_combine_matches_integration_of_two_disjoint_boxes():
    box_a, box_b = rb.Prism(0.4, 0.2, 0.3), rb.Prism(0.1, 0.5, 0.25)
    place_a = (np.eye(3), np.array([-0.5, 0.1, 0.0]))
    place_b = (_rotation(3), np.array([0.6, -0.2, 0.4]))  # rotated, at least 0.6 m away
    mass_a, mass_b = 2.0, 5.5
    pts_a, vol_a = quadrature(box_a)
    pts_b, vol_b = quadrature(box_b)
    points = np.concatenate([pts_a @ place_a[0].T + place_a[1], pts_b @ place_b[0].T + place_b[1]])
    masses = np.concatenate([vol_a * mass_a / box_a.volume, vol_b * mass_b / box_b.volume])
    mass, com, inertia = integrate(points, masses)
    combined = rb.combine(
        [box_a.mass_properties(mass_a).transformed(*place_a), box_b.mass_properties(mass_b).transformed(*place_b)]
    )
    assert combined.mass == pytest.approx(mass, rel=RTOL)
    np.testing.assert_allclose(combined.com, com, rtol=0, atol=1e-13)
    _assert_tensor(combined.inertia, inertia)


def test_circular_section_is_the_special_case_of_the_elliptical_one():
    np.testing.assert_allclose(
        rb.EllipticalCylinder(0.4, 0.05, 0.05).mass_properties(2.0).inertia,
        rb.Cylinder(0.4, 0.05).mass_properties(2.0).inertia,
        rtol=1e-15,
    )


def test_mass_properties_are_immutable_and_validated():
    mp = rb.Sphere(0.1).mass_properties(1.0)
    with pytest.raises(ValueError):
        mp.com[0] = 1.0
    with pytest.raises(ValueError):
        rb.MassProperties(1.0, np.zeros(3), np.array([[1.0, 0.1, 0], [0, 1, 0], [0, 0, 1]]))
    with pytest.raises(ValueError):
        rb.MassProperties(-1.0, np.zeros(3), np.eye(3))
    with pytest.raises(ValueError):
        rb.Cylinder(length=0.3, radius=0.0)
    with pytest.raises(ValueError):
        rb.Prism(0.1, float("nan"), 0.2)
    with pytest.raises(ValueError):
        rb.combine([])
