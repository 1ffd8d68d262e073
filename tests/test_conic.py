"""The hand-assembled conic form (``synthesis.conic``) and Clarabel's retry policy (``synthesis.solver``),
against values known in closed form or computed by numpy."""
import numpy as np
import pytest
import scipy.sparse as sp

from suspension_sim.synthesis import conic, solver


def test_svec_is_clarabels_upper_triangle_by_columns():
    M = np.array([[1.0, 2.0, 4.0], [2.0, 3.0, 5.0], [4.0, 5.0, 6.0]])
    r2 = np.sqrt(2.0)
    np.testing.assert_array_equal(conic.svec(M), [1.0, 2 * r2, 3.0, 4 * r2, 5 * r2, 6.0])
    np.testing.assert_array_equal(conic.smat(conic.svec(M), 3), M)
    # svec preserves the trace inner product: <A, B> = svec(A) . svec(B)
    rng = np.random.default_rng(1)
    A, B = (X + X.T for X in rng.normal(size=(2, 5, 5)))
    assert conic.svec(A) @ conic.svec(B) == pytest.approx(np.trace(A @ B), rel=1e-12)


def test_affine_expressions_evaluate_as_numpy_does():
    rng = np.random.default_rng(2)
    p = conic.LMIProgram()
    X, Y = p.symmetric(3), p.matrix(2, 3)
    A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 2))
    E = conic.bmat([[conic.He(A @ X + B @ Y), Y.T], [Y, -2.0 * np.eye(2)]]) - 0.5
    x = rng.normal(size=p.nvar)
    Xv, Yv = X.value(x), Y.value(x)
    assert np.array_equal(Xv, Xv.T)
    M = A @ Xv + B @ Yv
    ref = np.block([[M + M.T, Yv.T], [Yv, -2.0 * np.eye(2)]]) - 0.5
    np.testing.assert_allclose(E.value(x), ref, atol=1e-12)
    assert (X @ A).trace().value(x)[0, 0] == pytest.approx(np.trace(Xv @ A), rel=1e-12)


def test_largest_margin_is_the_smallest_eigenvalue():
    """maximize t s.t. M - t I >= 0 has the optimum lambda_min(M)."""
    rng = np.random.default_rng(3)
    M = rng.normal(size=(5, 5))
    M = M @ M.T
    p = conic.LMIProgram()
    t = p.scalar()
    tI = sum(np.eye(5)[:, [i]] @ t @ np.eye(5)[[i], :] for i in range(5))
    p.psd(M - tI)
    p.maximize(t)
    sol = conic.solve_data(*p.data())
    assert sol.status == "Solved"
    assert t.value(sol.x)[0, 0] == pytest.approx(np.linalg.eigvalsh(M).min(), rel=1e-6)


def test_schur_complement_program_has_the_known_optimum():
    """minimize t s.t. [[t, 1], [1, t]] >= 0 and t >= 0: the optimum is t = 1."""
    p = conic.LMIProgram()
    t = p.scalar()
    p.psd(conic.bmat([[t, np.ones((1, 1))], [np.ones((1, 1)), t]]))
    p.nonneg(t)
    p.minimize(t)
    sol = conic.solve_data(*p.data())
    assert sol.status == "Solved" and sol.objective == pytest.approx(1.0, rel=1e-6)


def test_infeasible_program_is_certified_not_retried():
    """X >= I and X <= -I: Clarabel certifies infeasibility on the first attempt."""
    p = conic.LMIProgram()
    X = p.symmetric(2)
    p.psd(X - np.eye(2))
    p.psd(-X - np.eye(2))
    p.minimize(X.trace())
    sol = conic.solve_data(*p.data())
    assert sol.status in conic.INFEASIBLE and sol.x is None and sol.attempts == 1


def test_block_pattern_gives_each_cone_one_column_pattern():
    pattern = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0]], bool)
    out = conic.block_pattern(pattern, [slice(0, 2), slice(2, 4)])
    np.testing.assert_array_equal(out, [[1, 1, 0], [1, 1, 0], [1, 0, 1], [1, 0, 1]])
    A = np.arange(12.0).reshape(4, 3) * pattern
    S = conic.sparse(A, out)
    assert isinstance(S, sp.csc_matrix) and S.nnz == out.sum()
    np.testing.assert_array_equal(S.toarray(), A)


def test_parametric_data_is_the_program_at_every_value():
    def build(q):
        p = conic.LMIProgram()
        X = p.symmetric(2)
        p.psd(-(conic.He(np.array([[-1.0, q[0]], [0.0, -2.0]]) @ X)) - np.eye(2) * (1 + q[1]))
        p.psd(X)
        p.minimize(X.trace())
        return p.data()

    data = conic.ParametricData(build, 2)
    for q in ((0.0, 0.0), (0.3, 2.0), (-1.5, 0.25)):
        A, b, c, _ = data.at(q)
        A_ref, b_ref, c_ref, _ = build(np.array(q))
        np.testing.assert_allclose(A.toarray(), A_ref, atol=1e-14)
        np.testing.assert_allclose(b, b_ref, atol=1e-14)
        np.testing.assert_allclose(c, c_ref, atol=1e-14)

    def not_affine(q):
        A, b, c, cones = build(q)
        return A * (1 + q[0] ** 2), b, c, cones

    with pytest.raises(ValueError, match="not affine"):
        conic.ParametricData(not_affine, 2)


class Panic(BaseException):
    """Stands in for pyo3's PanicException, which derives from BaseException."""


def test_retry_policy_moves_on_after_a_panic_and_stops_when_final():
    seen = []

    def once(extra):
        seen.append(extra)
        if len(seen) == 1:
            raise Panic("rust panicked")
        return "Solved"

    status, tries = solver.with_retries(once, solver.EQUILIBRATE_THEN_NOT, lambda s: s == "Solved")
    assert (status, tries) == ("Solved", 2) and seen == list(solver.EQUILIBRATE_THEN_NOT)
    status, tries = solver.with_retries(lambda extra: "Solved", solver.EQUILIBRATE_THEN_NOT, lambda s: s == "Solved")
    assert tries == 1
    status, tries = solver.with_retries(lambda extra: "AlmostSolved", solver.NOT_THEN_EQUILIBRATE,
                                        lambda s: s == "Solved")
    assert (status, tries) == ("AlmostSolved", 2)


def test_retry_policy_lets_keyboard_interrupt_through():
    def once(extra):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        solver.with_retries(once, solver.EQUILIBRATE_THEN_NOT, lambda s: True)


def test_every_solve_uses_the_shared_settings(monkeypatch):
    """Clarabel receives ``solver.LMI`` and ``solver.DIRECT`` and, on the retry, equilibration off."""
    import clarabel

    received = []
    real = clarabel.DefaultSolver

    def spy(P, c, A, b, cones, settings):
        received.append({k: getattr(settings, k) for k in [*solver.LMI, *solver.DIRECT, "equilibrate_enable"]})
        return real(P, c, A, b, cones, settings)

    monkeypatch.setattr(clarabel, "DefaultSolver", spy)
    p = conic.LMIProgram()
    t = p.scalar()
    p.nonneg(t - 1.0)
    p.minimize(t)
    conic.solve_data(*p.data())
    want = {**solver.LMI, **solver.DIRECT}
    assert all(received[0][k] == want[k] for k in want)
    assert received[0]["equilibrate_enable"] is True
