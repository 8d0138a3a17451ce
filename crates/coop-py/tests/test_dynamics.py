"""coop.Chain against the committed Pinocchio fixtures (tests/fixtures/*.json, written by
tests/fixtures/generate.py with Pinocchio 4.1), to 1e-9 relative against max(1, |reference|), as
the Rust fixture test."""

import json

import numpy as np
import pytest

import coop
from conftest import REPO

TOL = 1e-9
FIXTURES = sorted((REPO / "tests" / "fixtures").glob("*.json"))


def rel_err(ours, ref):
    ours, ref = np.asarray(ours), np.asarray(ref)
    assert ours.shape == ref.shape, (ours.shape, ref.shape)
    return float(np.max(np.abs(ours - ref) / np.maximum(1.0, np.abs(ref))))


def test_fixtures_exist():
    names = {f.stem for f in FIXTURES}
    assert {"two_link", "ur5", "panda"} <= names, names


@pytest.mark.parametrize("path", FIXTURES, ids=lambda p: p.stem)
def test_chain_matches_pinocchio(path):
    fx = json.loads(path.read_text())
    chain = coop.Chain.from_urdf(REPO / fx["urdf"], base=fx["base"], tip=fx["tip"])
    assert chain.joint_names == fx["joints"]
    assert chain.dof == len(fx["joints"])
    g = tuple(fx["gravity"])
    worst = {}
    for s in fx["samples"]:
        q, qd, qdd, tau_in = (np.array(s[k]) for k in ("q", "qd", "qdd", "tau_in"))
        got = {
            "M": chain.crba(q),
            "C": chain.coriolis(q, qd),
            "G": chain.generalized_gravity(q, gravity=g),
            "tau": chain.rnea(q, qd, qdd, gravity=g),
            "aba": chain.aba(q, qd, tau_in, gravity=g),
            "jacobian": chain.jacobian(q),
            "tip_pose": chain.fk(q),
        }
        for k, v in got.items():
            assert v.dtype == np.float64
            worst[k] = max(worst.get(k, 0.0), rel_err(v, s[k]))
    bad = {k: e for k, e in worst.items() if not e <= TOL}
    assert not bad, f"{fx['name']}: worst relative errors above {TOL}: {bad}"


def test_gravity_keyword_and_nle():
    chain = coop.Chain.from_urdf(REPO / "robots" / "two_link.urdf", "base_link", "tool")
    q, qd = np.array([0.3, -0.4]), np.array([0.5, 0.2])
    zero = np.zeros(2)
    # nle = rnea at zero acceleration; gravity enters linearly.
    np.testing.assert_allclose(chain.nle(q, qd), chain.rnea(q, qd, zero), rtol=0, atol=1e-14)
    g0 = chain.generalized_gravity(q, gravity=(0, 0, 0))
    np.testing.assert_array_equal(g0, zero)
    g1 = chain.generalized_gravity(q, gravity=(0, -9.81, 0))
    g2 = chain.generalized_gravity(q, gravity=(0, -19.62, 0))
    np.testing.assert_allclose(g2, 2 * g1, rtol=1e-14)
    # M is full symmetric and ABA inverts RNEA.
    M = chain.crba(q)
    np.testing.assert_array_equal(M, M.T)
    tau = chain.rnea(q, qd, np.array([1.0, -2.0]))
    np.testing.assert_allclose(chain.aba(q, qd, tau), [1.0, -2.0], atol=1e-12)


def test_outputs_are_new_arrays():
    chain = coop.Chain.from_urdf(REPO / "robots" / "two_link.urdf", "base_link", "tool")
    a = chain.crba(np.array([0.1, 0.2]))
    b = chain.crba(np.array([0.5, 1.2]))
    assert not np.shares_memory(a, b)
    assert a.flags["C_CONTIGUOUS"] and a.flags["WRITEABLE"]


def test_strided_input_is_read_correctly():
    chain = coop.Chain.from_urdf(REPO / "robots" / "panda.urdf", "panda_link0", "panda_hand")
    q = np.linspace(-1.0, 1.0, 14)
    strided = q[::2]
    assert not strided.flags["C_CONTIGUOUS"]
    np.testing.assert_array_equal(chain.crba(strided), chain.crba(strided.copy()))
