"""Tests of the theory package against independent computations and reference data.

The closed forms in ``theory`` are checked against a brute-force linear-elastic solve of the
same history (3x3 normal-stress elasticity with explicit stress-free reference strains per
phase, mixed stress/strain conditions solved with numpy.linalg), against direct numerical
geometry (Mohr-Coulomb tangency), against a Love-Weber sum over a random contact network, and
against the tables of docs/theory_anchors.md (reference data, provenance given with each table).

Tolerances: 1e-12 (relative or absolute on O(1) quantities) where two exact computations are
compared in double precision; half a unit of the last printed digit where a rounded table is
compared.
"""

import dataclasses
import math

import numpy as np
import pytest

import theory
from theory import jamming

EXACT = 1e-12  # two exact double-precision computations of O(1) quantities


def half_ulp(decimals):
    """Half a unit of the last printed digit, plus round-off, for rounded table values."""
    return 0.5 * 10.0**-decimals + 1e-12


# --- independent brute-force elasticity -------------------------------------------------------

def stiffness(e, nu):
    """3x3 isotropic stiffness on the normal components (x, y, z): lambda 11^T + 2G I."""
    lam = e * nu / ((1 + nu) * (1 - 2 * nu))
    shear = e / (2 * (1 + nu))
    return lam * np.ones((3, 3)) + 2 * shear * np.eye(3)


def solve_mixed(a, b, strain, stress):
    """Solve sigma = a @ eps - b where each component has either its strain or its stress given.

    ``strain`` and ``stress`` are length-3 lists holding a value or None (exactly one of the two
    per component). Returns the full (eps, sigma).
    """
    known_eps = np.array([s is not None for s in strain])
    eps_fixed = np.array([0.0 if s is None else s for s in strain])
    sig_fixed = np.array([0.0 if s is None else s for s in stress])
    # unknown vector u: eps_j where strain unknown, sigma_j where stress unknown
    m = np.zeros((3, 3))
    rhs = b - a @ eps_fixed + sig_fixed
    for j in range(3):
        if known_eps[j]:
            m[j, j] = -1.0  # unknown sigma_j enters row j of a @ eps - b - sigma = 0
        else:
            m[:, j] = a[:, j]
    u = np.linalg.solve(m, rhs)
    eps = np.where(known_eps, eps_fixed, u)
    sigma = a @ eps - b
    return eps, sigma


def brute_two_phase(xi_values, *, k0_init, p_conf, p_cem, k_c, e_u, e_b, nu_u, nu_b, k_t=None):
    """k0(xi) of the debond history by direct 3x3 solves, phases with explicit reference strains.

    Skeleton: sigma_u = C_u (eps - eps_u0), with eps_u0 chosen so that it carries
    (K_c P_cem, K_c P_cem, P_cem) at the cementation strain eps_cem (an arbitrary vector).
    Bonds: sigma_b = (1 - xi) C_b (eps - eps_cem). Loading: full stress prescribed. Dissolution:
    eps_x, eps_y frozen at the end of loading, sigma_z = P_conf, unknown eps_z, sigma_x, sigma_y.
    With ``k_t`` the skeleton responds to the dissolution strain increment with C_u whose lateral
    response to a vertical strain is k_t * M_u (a virgin oedometric skeleton).
    Returns (k0 array, loading stresses of skeleton and bonds).
    """
    c_u, c_b = stiffness(e_u, nu_u), stiffness(e_b, nu_b)
    eps_cem = np.array([1e-4, -3e-4, 7e-4])
    sigma_cem = np.array([k_c * p_cem, k_c * p_cem, p_cem])
    eps_u0 = eps_cem - np.linalg.solve(c_u, sigma_cem)
    target = np.array([k0_init * p_conf, k0_init * p_conf, p_conf])
    eps_l = np.linalg.solve(c_u + c_b, target + c_u @ eps_u0 + c_b @ eps_cem)
    sigma_u_l = c_u @ (eps_l - eps_u0)
    sigma_b_l = c_b @ (eps_l - eps_cem)
    d_u = c_u.copy()
    if k_t is not None:
        d_u[0, 2] = d_u[1, 2] = k_t * c_u[2, 2]
    k0 = []
    for xi in xi_values:
        a = d_u + (1 - xi) * c_b
        # sigma = sigma_u_l + d_u (eps - eps_l) + (1 - xi) c_b (eps - eps_cem)
        b = d_u @ eps_l - sigma_u_l + (1 - xi) * c_b @ eps_cem
        _, sigma = solve_mixed(a, b, [eps_l[0], eps_l[1], None], [None, None, p_conf])
        assert abs(sigma[0] - sigma[1]) < 1e-9 * p_conf  # axisymmetry kept
        k0.append(sigma[0] / p_conf)
    return np.array(k0), sigma_u_l, sigma_b_l


CASES = {
    "equal_nu_soft_bonds": dict(k0_init=0.2, p_conf=1e7, p_cem=1e5, k_c=1.0, e_u=8e7, e_b=3e8,
                                nu_u=0.2, nu_b=0.2),
    "equal_nu_high_k0": dict(k0_init=1.5, p_conf=1e6, p_cem=1e4, k_c=0.6, e_u=8e7, e_b=1e9,
                             nu_u=0.25, nu_b=0.25),
    "unequal_nu": dict(k0_init=0.7, p_conf=1e7, p_cem=1e5, k_c=1.0, e_u=1e8, e_b=3e8,
                       nu_u=0.2, nu_b=0.3),
    "unequal_nu_large_pcem": dict(k0_init=0.4, p_conf=1e5, p_cem=4e4, k_c=0.45, e_u=5e7,
                                  e_b=2e7, nu_u=0.35, nu_b=0.1),
}
XI = np.linspace(0.0, 1.0, 11)


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_two_phase_matches_brute_force(case):
    """two_phase_k0 equals an independent 3x3 elastic solve of the history at every xi.

    Covers equal and unequal Poisson ratios. Tolerance EXACT: both are exact linear algebra.
    """
    params = CASES[case]
    expected, _, _ = brute_two_phase(XI, **params)
    np.testing.assert_allclose(theory.two_phase_k0(XI, **params), expected, rtol=0, atol=EXACT)


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_two_phase_virgin_skeleton_matches_brute_force(case):
    """With a given skeleton ratio K_t (virgin K0,NC), two_phase_k0 equals the 3x3 solve.

    The brute force gives the skeleton a lateral response K_t M_u to vertical strain during
    dissolution. Tolerance EXACT: exact linear algebra on both sides.
    """
    params = CASES[case]
    expected, _, _ = brute_two_phase(XI, **params, k_t=0.38)
    np.testing.assert_allclose(theory.two_phase_k0(XI, **params, k_t=0.38), expected,
                               rtol=0, atol=EXACT)


@pytest.mark.parametrize("k_t", [None, 0.38])
@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_curve_from_the_split_stresses_matches_brute_force(case, k_t):
    """two_phase_k0_split, given the brute force's own phase stresses after loading (as the
    DEM gives them split contact by contact), its stiffness ratio r = M_b / M_u and the bond
    phase's lambda_b / M_b, equals the 3x3 solve at every xi, for an elastic (K_t =
    nu_u/(1 - nu_u)) and a virgin skeleton. Tolerance EXACT: exact linear algebra."""
    params = CASES[case]
    expected, sigma_u, sigma_b = brute_two_phase(XI, **params, k_t=k_t)

    def m_of(e, nu):  # constrained modulus M = lambda + 2 G [Pa]
        return e * (1 - nu) / ((1 + nu) * (1 - 2 * nu))

    nu_u, nu_b = params["nu_u"], params["nu_b"]
    got = theory.two_phase_k0_split(
        XI, sigma_h=sigma_u[0] + sigma_b[0], sigma_b_h=sigma_b[0], sigma_b_v=sigma_b[2],
        p_conf=params["p_conf"], k_t=nu_u / (1 - nu_u) if k_t is None else k_t,
        k_el=nu_b / (1 - nu_b),
        stiffness_ratio=m_of(params["e_b"], nu_b) / m_of(params["e_u"], nu_u))
    np.testing.assert_allclose(got, expected, rtol=0, atol=EXACT)


@pytest.mark.parametrize("case", CASES, ids=list(CASES))
def test_loading_split_and_final_from_stresses(case):
    """Loading stresses equal the brute-force phase stresses, and k0_final_from_stresses
    applied to the *brute-force* stresses reproduces the brute-force end value (xi = 1).

    This is the path the DEM check takes (stresses split into bond and grain sums). Tolerance:
    EXACT relative on stresses, EXACT absolute on k0.
    """
    params = CASES[case]
    k0_brute, sigma_u, sigma_b = brute_two_phase([1.0], **params)
    split = theory.two_phase_loading_stresses(**params)
    np.testing.assert_allclose([split.sigma_u_h, split.sigma_u_v, split.sigma_b_h, split.sigma_b_v],
                               [sigma_u[0], sigma_u[2], sigma_b[0], sigma_b[2]], rtol=EXACT,
                               atol=EXACT * params["p_conf"])
    k_t = params["nu_u"] / (1 - params["nu_u"])
    final = theory.two_phase_k0_final_from_stresses(sigma_u[0], sigma_b[2], params["p_conf"], k_t)
    assert final == pytest.approx(k0_brute[0], abs=EXACT)
    assert theory.two_phase_k0_final(**params) == pytest.approx(k0_brute[0], abs=EXACT)


def test_equal_nu_closed_form_is_linear():
    """For nu_u = nu_b the general solution equals the linear closed form with beta, k0_attr.

    Checked on 101 xi values for three k0_init; tolerance EXACT (both exact).
    """
    xi = np.linspace(0, 1, 101)
    for k0_init in (0.2, 0.7, 1.5):
        params = dict(CASES["equal_nu_soft_bonds"], k0_init=k0_init)
        beta = theory.bond_share(params["e_u"], params["e_b"])
        attr = theory.k0_attr(p_cem=params["p_cem"], p_conf=params["p_conf"], k_c=params["k_c"],
                              k_t=theory.k0_elastic(params["nu_u"]))
        linear = theory.two_phase_k0_linear(xi, k0_init=k0_init, beta=beta, k0_attractor=attr)
        np.testing.assert_allclose(theory.two_phase_k0(xi, **params), linear, rtol=0, atol=EXACT)


def test_equal_nu_final_value_any_skeleton_ratio():
    """For nu_u = nu_b the end value is (1 - beta) k0_init + beta k0_attr(K_t) for any K_t,
    checked against the brute-force solve with a virgin skeleton. Tolerance EXACT.
    """
    params = CASES["equal_nu_high_k0"]
    beta = theory.bond_share(params["e_u"], params["e_b"])
    attr = theory.k0_attr(p_cem=params["p_cem"], p_conf=params["p_conf"], k_c=params["k_c"],
                          k_t=0.45)
    expected, _, _ = brute_two_phase([1.0], **params, k_t=0.45)
    assert (1 - beta) * params["k0_init"] + beta * attr == pytest.approx(expected[0], abs=EXACT)


# docs/theory_anchors.md §2.3 table (check_theory.py block 2, printed to 4 decimals):
# P_conf = 10 MPa, P_cem = 0.1 MPa, K_c = 1, nu = 0.2, k0_attr = 0.2575; k0_final[beta][k0_init]
TABLE_2_3_K0_INIT = (0.2, 0.5, 0.8, 1.0)
TABLE_2_3 = {
    0.25: (0.2144, 0.4394, 0.6644, 0.8144),
    0.50: (0.2288, 0.3788, 0.5288, 0.6288),
    0.75: (0.2431, 0.3181, 0.3931, 0.4431),
    0.90: (0.2518, 0.2818, 0.3118, 0.3318),
    0.99: (0.2569, 0.2599, 0.2629, 0.2649),
}


@pytest.mark.parametrize("beta", TABLE_2_3, ids=[f"beta={b}" for b in TABLE_2_3])
def test_two_phase_table_2_3(beta):
    """The general two-phase end value reproduces docs/theory_anchors.md §2.3
    (E_b/E_u = beta/(1-beta)).

    Tolerance: half a unit of the 4th decimal (the table is rounded; two entries sit exactly
    on a rounding half, 0.37875 and 0.33175).
    """
    e_u = 1e8
    got = [theory.two_phase_k0_final(k0_init=k0, p_conf=1e7, p_cem=1e5, k_c=1.0, e_u=e_u,
                                     e_b=e_u * beta / (1 - beta), nu_u=0.2)
           for k0 in TABLE_2_3_K0_INIT]
    np.testing.assert_allclose(got, TABLE_2_3[beta], rtol=0, atol=half_ulp(4))
    attr = theory.k0_attr(p_cem=1e5, p_conf=1e7, k_c=1.0, k_t=theory.k0_elastic(0.2))
    assert attr == pytest.approx(0.2575, abs=EXACT)


@pytest.mark.parametrize("case", ["equal_nu_soft_bonds", "unequal_nu"])
def test_stiff_bond_limit_forgets_k0_init(case):
    """beta -> 1 (E_b = 1e9 E_u): the end value is k0_attr whatever k0_init, also for nu_u != nu_b.

    The departure from the limit is of order E_u/E_b = 1e-9, hence the tolerance 1e-8.
    """
    params = dict(CASES[case], e_b=1e9 * CASES[case]["e_u"])
    finals = [theory.two_phase_k0_final(**dict(params, k0_init=k0)) for k0 in (0.2, 0.7, 1.5)]
    attr = theory.k0_attr(p_cem=params["p_cem"], p_conf=params["p_conf"], k_c=params["k_c"],
                          k_t=theory.k0_elastic(params["nu_u"]))
    np.testing.assert_allclose(finals, attr, rtol=0, atol=1e-8)


def test_zero_cementation_pressure_is_vaughan_kwan():
    """P_cem = 0 reduces the two-phase path to Vaughan-Kwan with 1 - rho = xi beta (§2.3).

    Tolerance EXACT: both are exact closed forms of the same elastic problem.
    """
    params = dict(CASES["equal_nu_soft_bonds"], p_cem=0.0, k0_init=0.9)
    beta = theory.bond_share(params["e_u"], params["e_b"])
    expected = theory.vaughan_kwan_k0(0.9, 1 - XI * beta, params["nu_u"])
    np.testing.assert_allclose(theory.two_phase_k0(XI, **params), expected, rtol=0, atol=EXACT)


def test_unequal_nu_path_is_curved():
    """docs/theory_anchors.md §2.2: with nu_u = 0.2, nu_b = 0.3, E_b = 3 E_u the path departs
    from a straight line 'by up to 0.05'. The source does not give k0_init, p or K_c; with
    k0_init = 0.7, p = 0.01, K_c = 1 the departure is 0.052. The bounds [0.04, 0.06] reflect
    the one significant figure of the claim.
    """
    xi = np.linspace(0, 1, 201)
    k0 = theory.two_phase_k0(xi, **CASES["unequal_nu"])
    deviation = np.max(np.abs(k0 - (k0[0] + xi * (k0[-1] - k0[0]))))
    assert 0.04 < deviation < 0.06


# --- Vaughan & Kwan ------------------------------------------------------------------------

@pytest.mark.parametrize("k0i,nu0,nu1", [(0.5, 0.25, 0.25), (0.2, 0.3, 0.3), (1.5, 0.2, 0.35),
                                         (0.7, 0.3, 0.1)])
def test_vaughan_kwan_matches_brute_force(k0i, nu0, nu1):
    """vaughan_kwan_k0 equals a 3x3 solve: strains from a stress-free state at (K0i, K0i, 1),
    then stiffness (rho E0, nu1) at frozen lateral strains and sigma_z = 1. Changing nu included.

    Tolerance EXACT: exact linear algebra.
    """
    eps0 = np.linalg.solve(stiffness(1e8, nu0), [k0i, k0i, 1.0])
    for rho in (1.0, 0.7, 0.3, 1e-3):
        _, sigma = solve_mixed(stiffness(rho * 1e8, nu1), np.zeros(3), [eps0[0], eps0[1], None],
                               [None, None, 1.0])
        assert theory.vaughan_kwan_k0(k0i, rho, nu0, nu1) == pytest.approx(sigma[0], abs=EXACT)


def test_vaughan_kwan_example_sequence():
    """docs/theory_anchors.md §1.3 example: K0i = 0.5, nu = 0.25, rho = 1, 0.9, ..., 0 gives
    0.500, 0.483, 0.467, ..., 0.350, 0.333 (3 decimals printed; rho = 0 taken as the limit
    1e-15, outside the allowed range otherwise). Tolerance: half a unit of the 3rd decimal.
    """
    rho = np.array([1.0, 0.9, 0.8, 0.1, 1e-15])
    np.testing.assert_allclose(theory.vaughan_kwan_k0(0.5, rho, 0.25),
                               [0.500, 0.483, 0.467, 0.350, 0.333], rtol=0, atol=half_ulp(3))


# --- elastic references --------------------------------------------------------------------

def test_k0_elastic_matches_oedometric_solve():
    """k0_elastic equals sigma_x/sigma_z of a 3x3 solve with eps_x = eps_y = 0, sigma_z = 1,
    and docs/theory_anchors.md §3 (3 decimals). Tolerances: EXACT; half a unit of the 3rd decimal.
    """
    nus = np.array([0.10, 0.15, 0.20, 0.25, 0.30, 0.35])
    brute = [solve_mixed(stiffness(1.0, nu), np.zeros(3), [0.0, 0.0, None], [None, None, 1.0])[1][0]
             for nu in nus]
    np.testing.assert_allclose(theory.k0_elastic(nus), brute, rtol=0, atol=EXACT)
    np.testing.assert_allclose(theory.k0_elastic(nus), [0.111, 0.176, 0.250, 0.333, 0.429, 0.538],
                               rtol=0, atol=half_ulp(3))
    np.testing.assert_allclose(theory.nu_from_k0(theory.k0_elastic(nus)), nus, rtol=0, atol=EXACT)


def test_k0_elastic_window_matches_model():
    """Default window nu in [0.2, 0.3] gives [0.25, 0.43], as docs/model.md §1 states
    (2 decimals)."""
    lo, hi = theory.k0_elastic_window()
    assert lo == pytest.approx(0.25, abs=half_ulp(2))
    assert hi == pytest.approx(0.43, abs=half_ulp(2))


# docs/theory_anchors.md §3 table (check_theory.py block 4): phi, 1 - sin, Jaky 1944, Ka, Kp
# (4 decimals)
TABLE_3 = [(math.radians(20.0), 0.6580, 0.6021, 0.4903, 2.0396),
           (math.atan(0.36), 0.6613, 0.6055, 0.4940, 2.0244)]


@pytest.mark.parametrize("row", TABLE_3, ids=["phi=20deg", "phi=atan(0.36)"])
def test_jaky_rankine_table_3(row):
    """Jaky (both forms) and Rankine reproduce docs/theory_anchors.md §3, and K_a equals the
    independent form tan^2(pi/4 - phi/2). Tolerances: half a unit of the 4th decimal; EXACT.
    """
    phi, jaky48, jaky44, ka, kp = row
    got = [theory.jaky(phi), theory.jaky(phi, original=True), theory.rankine_active(phi),
           theory.rankine_passive(phi)]
    np.testing.assert_allclose(got, [jaky48, jaky44, ka, kp], rtol=0, atol=half_ulp(4))
    tan_form = math.tan(math.pi / 4 - phi / 2) ** 2
    assert theory.rankine_active(phi) == pytest.approx(tan_form, abs=EXACT)


# --- Mohr-Coulomb --------------------------------------------------------------------------

def envelope_distance(centre, phi, c):
    """Distance from (centre, 0) to the line tau = c + sigma tan(phi), by a 2-D cross product
    with two points of the line, (0, c) and (centre, c + centre tan(phi)) (a second point at the
    stress scale avoids the round-off of c + tan(phi) when c is large).
    """
    p1, p2 = np.array([0.0, c]), np.array([centre, c + centre * math.tan(phi)])
    q = np.array([centre, 0.0])
    d, w = p2 - p1, q - p1
    return abs(d[0] * w[1] - d[1] * w[0]) / np.hypot(*d)


# docs/theory_anchors.md §3, phi = 20 deg: c/sigma_v -> (k_active, k_passive), 4 decimals
TABLE_3_COHESION = {0.0: (0.4903, 2.0396), 0.05: (0.4203, 2.1824), 0.10: (0.3502, 2.3252),
                    0.20: (0.2102, 2.6109)}


@pytest.mark.parametrize("c_ratio", TABLE_3_COHESION, ids=[f"c/sv={c}" for c in TABLE_3_COHESION])
def test_k_active_passive_tangency_and_table(c_ratio):
    """At k_active and k_passive the Mohr circle touches the envelope: radius equals the
    numerically computed distance of its centre to the line (tolerance EXACT relative to
    sigma_v); values match docs/theory_anchors.md §3 (half a unit of the 4th decimal); is_failed
    flips across both limits (1e-6 on either side).
    """
    phi, sigma_v = math.radians(20.0), 2.0e6
    c = c_ratio * sigma_v
    for k in (theory.k_active(phi, c, sigma_v), theory.k_passive(phi, c, sigma_v)):
        centre, radius = theory.mohr_circle(sigma_v, k)
        assert radius == pytest.approx(envelope_distance(centre, phi, c), abs=EXACT * sigma_v)
    ka, kp = theory.k_active(phi, c, sigma_v), theory.k_passive(phi, c, sigma_v)
    np.testing.assert_allclose([ka, kp], TABLE_3_COHESION[c_ratio], rtol=0, atol=half_ulp(4))
    states = theory.is_failed(sigma_v, [ka - 1e-6, ka + 1e-6, kp - 1e-6, kp + 1e-6], phi, c)
    assert states.tolist() == [True, False, False, True]


def test_first_failure_linear_path():
    """A linear path k0 = 0.7 - 0.5 xi (5 samples) fails at the analytic crossing of k_active,
    for constant cohesion, cohesion given per sample, and cohesion c0 (1 - xi) as a callable:
    xi* = (0.7 - Ka + 2 (c0/sv) sqrt Ka) / (0.5 + 2 (c0/sv) sqrt Ka). The margin is linear in
    xi, so the interpolation is exact: tolerance EXACT.
    """
    phi, sigma_v, c0 = math.radians(20.0), 1e6, 2e4
    ka = float(theory.rankine_active(phi))
    xi = np.linspace(0, 1, 5)
    k0 = 0.7 - 0.5 * xi
    got = theory.first_failure_xi(xi, k0, sigma_v, phi)
    assert got == pytest.approx((0.7 - ka) / 0.5, abs=EXACT)
    s = 2 * c0 / sigma_v * math.sqrt(ka)
    assert theory.first_failure_xi(xi, k0, sigma_v, phi, c0) == pytest.approx((0.7 - ka + s) / 0.5,
                                                                              abs=EXACT)
    expected = (0.7 - ka + s) / (0.5 + s)
    for c in (lambda x: c0 * (1 - x), c0 * (1 - xi)):
        got = theory.first_failure_xi(xi, k0, sigma_v, phi, c)
        assert got == pytest.approx(expected, abs=EXACT)


def test_first_failure_quadratic_path_and_edge_cases():
    """A curved path k0 = 0.7 - 0.5 xi^2 on 11 samples: the error of the interpolated crossing
    is below the linear-interpolation bound h^2 max|g''| / (8 min|g'|) on the bracketing
    interval. A path that starts failed returns xi[0]; one that never fails returns nan; a
    rising path fails on the passive side at the exact crossing of k_passive (tolerance EXACT).
    """
    phi, sigma_v = math.radians(20.0), 1e6
    ka, kp = float(theory.rankine_active(phi)), float(theory.rankine_passive(phi))
    xi = np.linspace(0, 1, 11)
    exact = math.sqrt((0.7 - ka) / 0.5)
    # g(xi) = sigma_v [(1 - k0)/2 - (1 + k0)/2 sin phi], g' = sigma_v (1 + sin phi)/2 * xi
    slope = 0.5 * sigma_v * (1 + math.sin(phi))
    h = 0.1
    lo = math.floor(exact / h) * h
    bound = h**2 * slope / (8 * slope * lo)
    got = theory.first_failure_xi(xi, 0.7 - 0.5 * xi**2, sigma_v, phi)
    assert abs(got - exact) <= bound
    assert theory.first_failure_xi(xi, np.full(11, 0.3), sigma_v, phi) == 0.0
    assert math.isnan(theory.first_failure_xi(xi, np.full(11, 0.7), sigma_v, phi))
    rising = 1.5 + xi
    assert theory.first_failure_xi(xi, rising, sigma_v, phi) == pytest.approx(kp - 1.5, abs=EXACT)


# --- jamming -------------------------------------------------------------------------------

def test_jamming_references():
    """Reference values are frozen, carry a source and a docs/theory_anchors.md evidence tag, sit
    inside their stated bounds, and match the §5 numbers (exact copies: tolerance 0).
    """
    refs = jamming.REFERENCES
    with pytest.raises(dataclasses.FrozenInstanceError):
        refs["phi_j_frictionless"].value = 0.5
    for ref in refs.values():
        assert ref.source and ref.evidence in {"S", "D", "M", "NF"}
        if ref.bounds is not None:
            assert ref.bounds[0] <= ref.value <= ref.bounds[1]
    expected = {"phi_j_frictionless": 0.639, "z_c_frictionless": 6.0, "z_c_frictional_limit": 4.0,
                "phi_rlp": 0.55, "phi_agnolin_roux_mu03": 0.593, "z_agnolin_roux_mu03": 4.5}
    assert {k: r.value for k, r in refs.items()} == expected
    assert refs["phi_j_frictionless"].bounds == (0.63, 0.66)


def test_mean_overlap_against_love_weber_sum():
    """<h>/d = pi/(Z phi kappa) against a direct Love-Weber sum over a random network:
    N monodisperse grains in V = N pi d^3/(6 phi), N Z/2 contacts with random normals and
    overlaps, sigma = (1/V) sum kn h d n n^T, P = tr(sigma)/3, kappa = kn/(d P). The identity
    is exact for any normals (tr n n^T = 1): tolerance 1e-10 relative (sums of 3000 terms).
    Also docs/theory_anchors.md §5 table (3 significant figures: half a unit of the last digit).
    """
    rng = np.random.default_rng(0)
    n_grains, z, phi, d, kn = 2000, 4.5, 0.593, 2e-4, 1e5
    n_contacts = int(n_grains * z / 2)
    normals = rng.normal(size=(n_contacts, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    h = rng.uniform(0.5e-8, 1.5e-8, n_contacts)
    volume = n_grains * math.pi * d**3 / (6 * phi)
    sigma = np.einsum("c,ci,cj->ij", kn * h * d, normals, normals) / volume
    kappa = theory.stiffness_number(kn, d, np.trace(sigma) / 3)
    assert theory.mean_overlap_over_d(z, phi, kappa) == pytest.approx(h.mean() / d, rel=1e-10)
    table = theory.mean_overlap_over_d(np.array([6, 4.5, 4]), np.array([0.64, 0.593, 0.55]), 1.0)
    assert np.all(np.abs(table - [0.818, 1.18, 1.43]) <= [half_ulp(3), half_ulp(2), half_ulp(2)])


def test_fit_phi_j_recovers_known_value():
    """fit_phi_j on exact linear data p = a (phi - 0.639) recovers 0.639 (tolerance EXACT), and
    on noisy data (seeded, 2 % of the mean pressure) within 5 standard errors of the
    x-intercept (delta method: sigma/a sqrt(1/n + (mean(phi) - phi_J)^2 / Sxx)).
    """
    phi = np.linspace(0.645, 0.70, 12)
    p = theory.pressure_vs_phi(phi, 0.639, 3e6)
    assert theory.fit_phi_j(phi, p) == pytest.approx(0.639, abs=EXACT)
    noise = 0.02 * p.mean()
    noisy = p + np.random.default_rng(1).normal(0, noise, phi.size)
    sxx = np.sum((phi - phi.mean()) ** 2)
    se = noise / 3e6 * math.sqrt(1 / phi.size + (phi.mean() - 0.639) ** 2 / sxx)
    assert abs(theory.fit_phi_j(phi, noisy) - 0.639) < 5 * se


def test_fit_power_law_and_scaling_consistency():
    """fit_power_law recovers (3, 0.5) from exact data (tolerance EXACT relative), and the
    scaling laws compose: for Hertz (p ~ dphi^1.5) z_excess(p, exponent=1/3) grows as dphi^0.5,
    the exponent O'Hern et al. give for any potential (exact power laws: tolerance EXACT).
    """
    x = np.logspace(-6, -2, 9)
    prefactor, exponent = theory.fit_power_law(x, 3 * x**0.5)
    assert (prefactor, exponent) == pytest.approx((3, 0.5), rel=EXACT)
    dphi = np.logspace(-5, -2, 7)
    p = theory.pressure_vs_phi(0.639 + dphi, 0.639, 1.0, exponent=1.5)
    assert theory.fit_power_law(dphi, theory.z_excess(p, 2.0, exponent=1 / 3))[1] == pytest.approx(
        0.5, rel=1e-9)  # 1e-9: phi - phi_J recomputed from 0.639 + dphi loses ~1e-11 relative


# --- input validation ----------------------------------------------------------------------

BAD_INPUTS = [
    ("nu", lambda: theory.k0_elastic(0.5)),
    ("nu", lambda: theory.k0_elastic(0.0)),
    ("nu", lambda: theory.vaughan_kwan_k0(0.5, 0.5, 0.6)),
    ("nu_final", lambda: theory.vaughan_kwan_k0(0.5, 0.5, 0.2, -0.1)),
    ("stiffness_ratio", lambda: theory.vaughan_kwan_k0(0.5, 0.0, 0.2)),
    ("stiffness_ratio", lambda: theory.vaughan_kwan_k0(0.5, 1.1, 0.2)),
    ("p_cem", lambda: theory.two_phase_k0(0.5, **dict(CASES["unequal_nu"], p_cem=-1.0))),
    ("p_conf", lambda: theory.two_phase_k0_final(**dict(CASES["unequal_nu"], p_conf=0.0))),
    ("nu_b", lambda: theory.two_phase_k0(0.5, **dict(CASES["unequal_nu"], nu_b=0.5))),
    ("xi", lambda: theory.two_phase_k0([0.0, 1.1], **CASES["unequal_nu"])),
    ("xi", lambda: theory.two_phase_k0_linear(-0.1, k0_init=0.5, beta=0.5, k0_attractor=0.3)),
    ("k_t", lambda: theory.two_phase_k0(0.5, **CASES["unequal_nu"], k_t=-0.2)),
    ("phi", lambda: theory.jaky(math.pi / 2)),
    ("c", lambda: theory.k_active(0.3, c=-1.0)),
    ("sigma_v", lambda: theory.is_failed(-1.0, 0.5, 0.3)),
    ("xi", lambda: theory.first_failure_xi([0.0, 2.0], [0.5, 0.4], 1.0, 0.3)),
    ("k0", lambda: theory.nu_from_k0(1.2)),
    ("p", lambda: theory.fit_phi_j([0.65], [1.0])),
]


@pytest.mark.parametrize("name,call", BAD_INPUTS,
                         ids=[f"{n}-{i}" for i, (n, _) in enumerate(BAD_INPUTS)])
def test_bad_input_names_parameter(name, call):
    """Out-of-range input raises ValueError whose message names the offending parameter."""
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        call()
