"""fit_dask: partial normal equations on workers, summed in a tree, solved once."""

import numpy as np
import pytest

da = pytest.importorskip("dask.array")

from sklearn_kbm import KBMForwardKinematics, KBMInverseDynamics  # noqa: E402
from sklearn_kbm.datasets import (  # noqa: E402
    load_robot,
    make_forward_kinematics,
    make_inverse_dynamics,
)
from sklearn_kbm.distributed import fit_dask  # noqa: E402


@pytest.mark.parametrize(
    "kw",
    [
        dict(structure="paper"),
        dict(structure="lagrangian", friction=True),
        dict(structure="lagrangian", alpha="auto", basis="fourier"),
        dict(structure="lagrangian", estimation="bayesian"),
        dict(structure="lagrangian", estimation="sparse"),
    ],
    ids=lambda kw: "-".join(map(str, kw.values())),
)
def test_fit_dask_equals_fit(kw):
    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 700, noise=0.02, random_state=0)
    Xt, _ = make_inverse_dynamics(robot, 200, random_state=1)
    ref = KBMInverseDynamics(**kw).fit(X, y)
    Xd = da.from_array(X, chunks=(100, -1))
    yd = da.from_array(y, chunks=(100, -1))
    got = fit_dask(KBMInverseDynamics(**kw), Xd, yd, split_every=3)
    scale = np.abs(ref.predict(Xt)).max()
    np.testing.assert_allclose(got.predict(Xt), ref.predict(Xt), atol=1e-9 * scale)
    np.testing.assert_allclose(got.output_weights_, ref.output_weights_)
    assert got.n_samples_seen_ == 700


def test_fit_dask_noise_free_is_exact_like_fit():
    robot = load_robot("ur5", n_joints=4)
    Q, P = make_forward_kinematics(robot, 400, random_state=0)
    Qt, Pt = make_forward_kinematics(robot, 300, random_state=1)
    model = fit_dask(
        KBMForwardKinematics(),
        da.from_array(Q, chunks=(64, -1)),
        da.from_array(P, chunks=(64, -1)),
    )
    np.testing.assert_allclose(model.predict(Qt), Pt, atol=1e-10)
    fit = KBMForwardKinematics().fit(Q, P)
    np.testing.assert_allclose(
        model.coef_, fit.coef_, atol=1e-9 * np.abs(fit.coef_).max()
    )


def test_fit_dask_on_a_local_cluster_of_two_processes():
    # FK, paper and Lagrangian (output_weights="auto", friction), chunks that
    # do not divide the data, against the in-memory fit to 1e-10 relative
    distributed = pytest.importorskip("distributed")
    robot = load_robot("puma560", n_joints=3, friction=True)
    X, y = make_inverse_dynamics(robot, 650, noise=0.01, random_state=0)
    Q, P = make_forward_kinematics(robot, 300, random_state=0)
    Xt, _ = make_inverse_dynamics(robot, 100, random_state=1)
    cases = [
        (KBMForwardKinematics(), Q, P, Q[:50]),
        # (Coulomb columns of the paper structure sum to its constant column
        # when no joint rests: viscous friction only here)
        (KBMInverseDynamics(structure="paper", friction="viscous"), X, y, Xt),
        (KBMInverseDynamics(structure="lagrangian", friction=True), X, y, Xt),
    ]
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster),
    ):
        for est, A, b, At in cases:
            ref = type(est)(**est.get_params()).fit(A, b)
            got = fit_dask(
                est,
                da.from_array(A, chunks=(137, -1)),
                da.from_array(b, chunks=(137, -1)),
            )
            scale = np.abs(ref.predict(At)).max()
            np.testing.assert_allclose(
                got.predict(At), ref.predict(At), atol=1e-10 * scale
            )


def test_fit_dask_nan_chunk_gives_the_in_memory_error():
    robot = load_robot("puma560", n_joints=3)
    X, y = make_inverse_dynamics(robot, 300, random_state=0)
    X[250, 2] = np.nan
    with pytest.raises(ValueError) as mem:
        KBMInverseDynamics().fit(X, y)
    with pytest.raises(ValueError) as dist:
        fit_dask(
            KBMInverseDynamics(),
            da.from_array(X, chunks=(100, -1)),
            da.from_array(y, chunks=(100, -1)),
        )
    assert str(dist.value) == str(mem.value)


def test_fit_dask_bad_input():
    X = np.zeros((10, 9))
    with pytest.raises(TypeError, match="dask arrays"):
        fit_dask(KBMInverseDynamics(), X, X[:, :3])
    Xd = da.from_array(np.zeros((10, 9)), chunks=(5, 3))
    with pytest.raises(ValueError, match="chunked along the samples only"):
        fit_dask(KBMInverseDynamics(), Xd, da.zeros((10, 3), chunks=(5, 3)))
    Xd = da.from_array(np.zeros((10, 9)), chunks=(5, -1))
    with pytest.raises(ValueError, match="row chunks"):
        fit_dask(KBMInverseDynamics(), Xd, da.zeros((10, 3), chunks=(4, 3)))
