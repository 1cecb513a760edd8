"""k0 of a softening elastic material in the oedometer (docs/model.md §9,
docs/theory_anchors.md §1-§2).

Both models are linear-elastic and *secant*: a phase's stress is its current stiffness times
its strain from its own stress-free reference, so lost stiffness takes its stress with it.
Vaughan & Kwan (1984) soften one solid (§1); the two-phase model (§2) puts a skeleton (E_u, nu_u)
in parallel with bonds (E_b, nu_b) whose stiffness decays as (1 - xi) E_b. Compression positive,
stresses [Pa], strains [-], sigma_x = sigma_y. ``docs/theory.md`` gives the derivations.
"""

from typing import NamedTuple

import numpy as np

from theory._validate import check_nonnegative, check_poisson, check_positive, check_range


class LoadingStresses(NamedTuple):
    """Vertical (_v) and lateral (_h) stress [Pa] of skeleton (u) and bonds (b) after loading."""

    sigma_u_v: float
    sigma_u_h: float
    sigma_b_v: float
    sigma_b_h: float


def vaughan_kwan_k0(k0_initial, stiffness_ratio, nu, nu_final=None):
    r"""k0 after a secant stiffness loss at constant vertical stress and zero lateral strain.

    .. math::

        K_0(\rho) = \rho\,\frac{K_{0i}(1 - \nu_0) - \nu_0}{1 - \nu_1} + \frac{\nu_1}{1 - \nu_1}
        \;\xrightarrow{\nu_1 = \nu_0 = \nu}\; \rho K_{0i} + (1 - \rho)\frac{\nu}{1 - \nu}

    Parameters
    ----------
    k0_initial : array_like
        k0 before softening, K0i [-], >= 0.
    stiffness_ratio : array_like
        rho = E1/E0 [-], in (0, 1]; 1 - rho is the degree of weathering.
    nu, nu_final : float
        Poisson ratio before (nu_0) and after (nu_1, defaults to ``nu``) softening [-], in (0, 0.5).

    Returns
    -------
    numpy.ndarray or numpy.float64
        k0 after softening [-]; tends to nu_1/(1 - nu_1) as rho -> 0, whatever K0i.

    Notes
    -----
    Superposition (docs/theory_anchors.md §1.2): drop E0 -> E1 at frozen strains, then add back the
    lost vertical stress under zero lateral strain at the new stiffness. The material is
    elastic from a stress-free state at zero strain. Reconstruction [D],
    docs/theory_anchors.md §1.3; the text of Vaughan & Kwan (1984), Geotechnique 34(1), was not
    read [NF].
    """
    k0_initial = check_nonnegative("k0_initial", k0_initial)
    rho = check_range("stiffness_ratio", stiffness_ratio, 0.0, 1.0, low_open=True)
    nu0 = check_poisson("nu", nu)
    nu1 = nu0 if nu_final is None else check_poisson("nu_final", nu_final)
    return rho * (k0_initial * (1.0 - nu0) - nu0) / (1.0 - nu1) + nu1 / (1.0 - nu1)


def _constrained_moduli(e, nu):
    """Lame modulus lambda and constrained modulus M = lambda + 2G [Pa] of an isotropic solid."""
    lam = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    shear = e / (2.0 * (1.0 + nu))
    return lam, lam + 2.0 * shear


def _axisymmetric_stiffness(e, nu):
    """2x2 map (eps_v, eps_h) -> (sigma_v, sigma_h) of an isotropic solid with eps_x = eps_y."""
    lam, m = _constrained_moduli(e, nu)
    return np.array([[m, 2.0 * lam], [lam, m + lam]])


def two_phase_loading_stresses(*, k0_init, p_conf, p_cem, k_c, e_u, e_b, nu_u, nu_b=None):
    r"""Split the loading increment between skeleton and bonds (docs/theory_anchors.md §2.1,
    step 2).

    .. math::

        \Delta\varepsilon_L = (C_u + C_b)^{-1}\,\Delta\sigma_L,\quad
        \sigma^b_L = C_b\,\Delta\varepsilon_L,\quad
        \sigma^u_L = \sigma_{cem} + C_u\,\Delta\varepsilon_L

    with :math:`\Delta\sigma_L = (P_{conf} - P_{cem},\ k_{0,init} P_{conf} - K_c P_{cem})` and
    :math:`\sigma_{cem} = (P_{cem}, K_c P_{cem})`.

    Parameters
    ----------
    k0_init : float
        k0 at the end of loading [-], >= 0.
    p_conf, p_cem : float
        Vertical confining stress P_conf (> 0) and stress at cementation P_cem (>= 0) [Pa].
    k_c : float
        k0 of the unbonded skeleton at cementation [-], >= 0 (measure it in the DEM).
    e_u, e_b : float
        Young moduli of the skeleton (> 0) and of the intact bond phase (>= 0) [Pa].
    nu_u, nu_b : float
        Poisson ratios [-], in (0, 0.5); ``nu_b`` defaults to ``nu_u``.

    Returns
    -------
    LoadingStresses
        Vertical and lateral stress of each phase [Pa]. Both phases respond elastically with
        the same strain (Voigt), axisymmetric laterally. Derived [D], docs/theory_anchors.md §2.1.
    """
    k0_init = float(check_nonnegative("k0_init", k0_init))
    p_conf = float(check_positive("p_conf", p_conf))
    p_cem = float(check_nonnegative("p_cem", p_cem))
    k_c = float(check_nonnegative("k_c", k_c))
    e_u, nu_u = float(check_positive("e_u", e_u)), float(check_poisson("nu_u", nu_u))
    nu_b = nu_u if nu_b is None else float(check_poisson("nu_b", nu_b))
    c_u = _axisymmetric_stiffness(e_u, nu_u)
    c_b = _axisymmetric_stiffness(float(check_nonnegative("e_b", e_b)), nu_b)
    d_eps = np.linalg.solve(c_u + c_b, [p_conf - p_cem, k0_init * p_conf - k_c * p_cem])
    sigma_b = c_b @ d_eps
    sigma_u = np.array([p_cem, k_c * p_cem]) + c_u @ d_eps
    return LoadingStresses(*map(float, (*sigma_u, *sigma_b)))


def two_phase_k0_final_from_stresses(sigma_u_h, sigma_b_v, p_conf, k_t):
    r"""k0 once every bond is gone, from the phase stresses at the end of loading (§2.4).

    .. math:: k_{0,final} = \frac{\sigma^u_{h,L} + K_t\,\sigma^b_{v,L}}{P_{conf}}

    The vertical load the bonds carried passes to the skeleton with its incremental
    oedometric ratio K_t; the lateral stress the bonds carried disappears.

    Parameters
    ----------
    sigma_u_h, sigma_b_v : array_like
        Lateral stress of the grain contacts and vertical stress of the bonds after loading [Pa].
    p_conf : array_like
        Vertical stress held during dissolution [Pa], > 0.
    k_t : array_like
        Skeleton's incremental ratio d(sigma_h)/d(sigma_v) at zero lateral strain [-], >= 0:
        nu_u/(1 - nu_u) if the transfer stays elastic, about K0,NC for a virgin compression.

    Returns
    -------
    numpy.ndarray or numpy.float64
        k0 at xi = 1 [-].

    Notes
    -----
    Holds for each lateral direction separately and needs no axisymmetry, so it applies to
    DEM stresses split into bond and grain-contact Love-Weber sums. Derived [D],
    docs/theory_anchors.md §2.2 and §2.4.
    """
    sigma_u_h = check_range("sigma_u_h", sigma_u_h)
    sigma_b_v = check_range("sigma_b_v", sigma_b_v)
    p_conf = check_positive("p_conf", p_conf)
    k_t = check_nonnegative("k_t", k_t)
    return (sigma_u_h + k_t * sigma_b_v) / p_conf


def two_phase_k0(xi, *, k0_init, p_conf, p_cem, k_c, e_u, e_b, nu_u, nu_b=None, k_t=None):
    r"""k0(xi) of the two-phase model during dissolution, any nu_u and nu_b (§2.2).

    .. math::

        \delta\varepsilon_v(\xi) = \frac{\xi\,\sigma^b_{v,L}}{M_u + (1 - \xi) M_b},\qquad
        k_0(\xi) = \frac{k_{0,init} P_{conf} - \xi\,\sigma^b_{h,L}
                   + [K_t M_u + (1 - \xi)\lambda_b]\,\delta\varepsilon_v}{P_{conf}}

    Parameters
    ----------
    xi : array_like
        Fraction of bond stiffness lost [-], in [0, 1].
    k0_init, p_conf, p_cem, k_c, e_u, e_b, nu_u, nu_b
        As in :func:`two_phase_loading_stresses`.
    k_t : float, optional
        Skeleton's incremental oedometric ratio [-], >= 0; defaults to the elastic
        nu_u/(1 - nu_u). Give the unbonded skeleton's K0,NC when the transfer is a virgin
        compression (docs/theory_anchors.md §2.4).

    Returns
    -------
    numpy.ndarray or numpy.float64
        k0 [-], shaped like ``xi``; k0(0) = k0_init.

    Notes
    -----
    Lateral walls fixed, vertical stress held at P_conf; bond stress damaged secantly,
    sigma_b = (1 - xi) C_b (eps - eps_cem); the skeleton takes the extra vertical strain with
    constrained modulus M_u and lateral stiffness K_t M_u (= lambda_u when elastic). Curved in
    xi unless nu_u = nu_b and K_t = nu_u/(1 - nu_u) (then see :func:`two_phase_k0_linear`).
    Derived [D], docs/theory_anchors.md §2.2.
    """
    xi = check_range("xi", xi, 0.0, 1.0)
    nu_b = nu_u if nu_b is None else nu_b
    split = two_phase_loading_stresses(k0_init=k0_init, p_conf=p_conf, p_cem=p_cem, k_c=k_c,
                                       e_u=e_u, e_b=e_b, nu_u=nu_u, nu_b=nu_b)
    k_t = nu_u / (1.0 - nu_u) if k_t is None else float(check_nonnegative("k_t", k_t))
    _, m_u = _constrained_moduli(float(e_u), float(nu_u))
    lam_b, m_b = _constrained_moduli(float(e_b), float(nu_b))
    d_eps_v = xi * split.sigma_b_v / (m_u + (1.0 - xi) * m_b)
    sigma_h = k0_init * p_conf - xi * split.sigma_b_h + (k_t * m_u + (1.0 - xi) * lam_b) * d_eps_v
    return sigma_h / p_conf


def two_phase_k0_final(*, k0_init, p_conf, p_cem, k_c, e_u, e_b, nu_u, nu_b=None, k_t=None):
    """k0 of the two-phase model once every bond is gone (xi = 1), any nu_u and nu_b.

    Parameters are those of :func:`two_phase_k0`. Returns k0 [-] as a float. Combines
    :func:`two_phase_loading_stresses` with :func:`two_phase_k0_final_from_stresses`
    (docs/theory_anchors.md §2.2, [D]).
    """
    split = two_phase_loading_stresses(k0_init=k0_init, p_conf=p_conf, p_cem=p_cem, k_c=k_c,
                                       e_u=e_u, e_b=e_b, nu_u=nu_u, nu_b=nu_b)
    k_t = nu_u / (1.0 - nu_u) if k_t is None else k_t
    return float(two_phase_k0_final_from_stresses(split.sigma_u_h, split.sigma_b_v, p_conf, k_t))


def bond_share(e_u, e_b):
    r"""Share beta [-] of a loading increment the bonds carry when both phases have the same nu.

    .. math:: \beta = \frac{E_b}{E_u + E_b}

    ``e_u`` (> 0) and ``e_b`` (>= 0) are the Young moduli [Pa] of the skeleton and of the
    intact bond phase; beta lies in [0, 1). docs/theory_anchors.md §2.3 [D].
    """
    e_u = check_positive("e_u", e_u)
    e_b = check_nonnegative("e_b", e_b)
    return e_b / (e_u + e_b)


def k0_attr(*, p_cem, p_conf, k_c, k_t):
    r"""k0 the two-phase model tends to for stiff bonds (beta -> 1), whatever k0_init (§2.3).

    .. math:: k_0^{attr} = K_c\,p + K_t\,(1 - p), \qquad p = P_{cem}/P_{conf}

    Parameters
    ----------
    p_cem, p_conf : array_like
        Vertical stress at cementation (>= 0) and confining stress (> 0) [Pa].
    k_c : array_like
        k0 of the unbonded skeleton at cementation [-], >= 0.
    k_t : array_like
        Skeleton's incremental oedometric ratio [-], >= 0: K_el = nu/(1 - nu) in
        docs/theory_anchors.md §2.3, or K0,NC for a virgin transfer (§2.4).

    Returns
    -------
    numpy.ndarray or numpy.float64
        k0_attr [-]. With nu_u = nu_b the end value is (1 - beta) k0_init + beta k0_attr for
        any K_t, but k0(xi) is linear only for K_t = K_el. Derived [D],
        docs/theory_anchors.md §2.3.
    """
    p_cem = check_nonnegative("p_cem", p_cem)
    p = p_cem / check_positive("p_conf", p_conf)
    return check_nonnegative("k_c", k_c) * p + check_nonnegative("k_t", k_t) * (1.0 - p)


def two_phase_k0_linear(xi, *, k0_init, beta, k0_attractor):
    r"""Closed-form k0(xi) of the two-phase model for nu_u = nu_b and an elastic skeleton (§2.3).

    .. math:: k_0(\xi) = k_{0,init} + \xi\,\beta\,(k_0^{attr} - k_{0,init})

    ``xi`` [-] in [0, 1]; ``k0_init`` [-] >= 0; ``beta`` [-] in [0, 1], :func:`bond_share`;
    ``k0_attractor`` [-] >= 0, :func:`k0_attr` with K_t = nu/(1 - nu). Returns k0 [-] shaped
    like ``xi``. beta -> 1 gives k0_attr whatever k0_init; P_cem = 0 reduces to
    :func:`vaughan_kwan_k0` with 1 - rho = xi beta. Derived [D], docs/theory_anchors.md §2.3.
    """
    xi = check_range("xi", xi, 0.0, 1.0)
    k0_init = check_nonnegative("k0_init", k0_init)
    beta = check_range("beta", beta, 0.0, 1.0)
    k0_attractor = check_nonnegative("k0_attractor", k0_attractor)
    return k0_init + xi * beta * (k0_attractor - k0_init)


def two_phase_k0_split(xi, *, sigma_h, sigma_b_h, sigma_b_v, p_conf, k_t, k_el,
                       stiffness_ratio):
    r"""k0(xi) of the two-phase model from a measured split of the stresses at the end of
    loading (§2.2 with the phase stresses given, not modelled).

    .. math::

        k_0(\xi) = \frac{1}{P_{conf}}\left[\sigma_h - \xi\,\sigma^b_h
            + \frac{K_t + (1 - \xi)\,r\,K_{el}}{1 + (1 - \xi)\,r}\;\xi\,\sigma^b_v\right],
        \qquad r = M_b / M_u

    the vertical strain d eps_v = xi sigma^b_v / (M_u + (1 - xi) M_b) that holds sigma_v at
    P_conf as the bond phase softens, answered laterally by the skeleton (K_t M_u) and by
    what is left of the bonds ((1 - xi) lambda_b = (1 - xi) r K_el M_u, the bond phase on
    the skeleton's geometry).

    Parameters
    ----------
    xi : array_like
        Fraction of the bond phase's stiffness lost [-], in [0, 1].
    sigma_h : float
        Total lateral stress at the end of loading [Pa] (k0_init P_conf).
    sigma_b_h, sigma_b_v : float
        The parts of the lateral and vertical stress the bonds hold [Pa].
    p_conf : float
        Vertical stress held during the dissolution [Pa], > 0.
    k_t, k_el : float
        The skeleton's incremental ratio of the transfer and its elastic ratio
        lambda/M [-], >= 0.
    stiffness_ratio : float
        r = M_b / M_u [-], >= 0 (E_b / E_u for equal Poisson ratios).

    Returns
    -------
    numpy.ndarray or numpy.float64
        k0 [-], shaped like ``xi``: sigma_h / P_conf at xi = 0, and
        :func:`two_phase_k0_final_from_stresses` at xi = 1 (the terms in r drop out).

    Notes
    -----
    :func:`two_phase_k0` with its loading split (:func:`two_phase_loading_stresses`)
    replaced by the measured one, and lambda_b / M_b = K_el. Derived [D],
    docs/theory.md §5.
    """
    xi = check_range("xi", xi, 0.0, 1.0)
    p_conf = check_positive("p_conf", p_conf)
    k_t = check_nonnegative("k_t", k_t)
    k_el = check_nonnegative("k_el", k_el)
    r = check_nonnegative("stiffness_ratio", stiffness_ratio)
    left = (1.0 - xi) * r
    return (sigma_h - xi * sigma_b_h + (k_t + left * k_el) / (1.0 + left) * xi * sigma_b_v) / p_conf
