"""sklearn_kbm.datasets against independent truths: the Robotics Toolbox's
PUMA 560 (committed reference torques), Pinocchio on the raw URDFs, closed forms."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from sklearn_kbm.datasets import (
    example_robot_data_dir,
    figure_eight,
    list_robots,
    load_robot,
    make_forward_kinematics,
    make_inverse_dynamics,
    paper_regions,
    sample_ranges,
)
from sklearn_kbm.datasets._load_robot import _ERD_ARMS
from sklearn_kbm.datasets._trajectory import figure_eight_point

REF = np.load(Path(__file__).parent / "data" / "puma560_rtb_reference.npz")


@pytest.mark.parametrize("armature", [False, True])
@pytest.mark.parametrize("friction", [False, True])
def test_puma_torques_equal_robotics_toolbox(armature, friction):
    robot = load_robot("puma560", armature=armature, friction=friction)
    X = np.hstack([REF["q"], REF["qd"], REF["qdd"]])
    ref = REF[f"tau_armature{int(armature)}_friction{int(friction)}"]
    tau = robot.inverse_dynamics(X)
    assert np.abs(tau - ref).max() < 1e-10 * np.abs(ref).max()


def test_puma_inertia_and_gravity_equal_robotics_toolbox():
    robot = load_robot("puma560")
    M = robot.inertia_matrix(REF["q"])
    assert np.abs(M - REF["M"]).max() < 1e-12
    assert np.abs(robot.gravity(REF["q"]) - REF["g"]).max() < 1e-12
    for name in ("qz", "qr", "qn"):
        from sklearn_kbm.datasets._puma import load_puma560_data

        q = load_puma560_data()["named_configurations"][name]
        assert np.abs(robot.gravity([q])[0] - REF[f"g_{name}"]).max() < 1e-12
    # qz: arm stretched horizontally along x, gravity load of joint 2 in closed form
    # (sum of link moments about the shoulder axis)
    assert np.abs(REF["g_qn"][1] - 31.6399) < 1e-4


def test_puma_gravity_is_gradient_of_potential():
    """h(q) = dV/dq with V = -sum m_i g . c_i(q), from the DH chain by finite differences."""
    from sklearn_kbm.datasets._puma import load_puma560_data

    links = load_puma560_data()["links"]

    def potential(q):
        T = np.eye(4)
        V = 0.0
        for qi, lk in zip(q, links):
            c, s = np.cos(qi), np.sin(qi)
            ca, sa = np.cos(lk["alpha"]), np.sin(lk["alpha"])
            A = np.array(
                [
                    [c, -s * ca, s * sa, lk["a"] * c],
                    [s, c * ca, -c * sa, lk["a"] * s],
                    [0, sa, ca, lk["d"]],
                    [0, 0, 0, 1],
                ]
            )
            T = T @ A
            com = T @ np.r_[lk["com"], 1.0]
            V += lk["mass"] * 9.81 * com[2]
        return V

    robot = load_robot("puma560")
    rng = np.random.default_rng(0)
    Q = rng.uniform(-np.pi, np.pi, (10, 6))
    h = 1e-6
    for q, g in zip(Q, robot.gravity(Q)):
        fd = [
            (potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(6)
        ]
        assert np.abs(g - fd).max() < 1e-6


def test_inertia_matrix_is_the_kinetic_energy_and_positive_definite():
    """1/2 qd^T M(q) qd equals Pinocchio's kinetic energy (computed from the link
    velocities, not from the CRBA), and M is positive definite."""
    rng = np.random.default_rng(1)
    for name in ("puma560", "ur5", "panda"):
        robot = load_robot(name)
        Q = rng.uniform(-3, 3, (20, robot.n_joints))
        Qd = rng.uniform(-2, 2, (20, robot.n_joints))
        M = robot.inertia_matrix(Q)
        data = robot.model.createData()
        for q, qd, Ms in zip(Q, Qd, M):
            T = pin.computeKineticEnergy(robot.model, data, robot.config(q), qd)
            assert abs(0.5 * qd @ Ms @ qd - T) < 1e-12 * max(1.0, T)
        assert np.all(np.linalg.eigvalsh(M) > 0)


@pytest.mark.parametrize("name", sorted(_ERD_ARMS))
def test_arm_torques_equal_rnea_on_raw_urdf(name):
    """Independent of the reduction: the raw URDF model with the gripper joints
    held at their neutral position and at rest gives the same arm torques."""
    robot = load_robot(name)
    rel, grippers, _ = _ERD_ARMS[name]
    full = pin.buildModelFromUrdf(str(example_robot_data_dir() / rel))
    data = full.createData()
    X, tau = make_inverse_dynamics(robot, 20, random_state=0)
    n = robot.n_joints
    arm = [full.getJointId(j) for j in robot.joint_names]
    for x, t in zip(X, tau):
        q = pin.neutral(full)
        v = np.zeros(full.nv)
        a = np.zeros(full.nv)
        for k, jid in enumerate(arm):
            jm = full.joints[jid]
            if jm.nq == 2:
                q[jm.idx_q : jm.idx_q + 2] = np.cos(x[k]), np.sin(x[k])
            else:
                q[jm.idx_q] = x[k]
            v[jm.idx_v] = x[n + k]
            a[jm.idx_v] = x[2 * n + k]
        full_tau = pin.rnea(full, data, q, v, a)
        ref = np.array([full_tau[full.joints[j].idx_v] for j in arm])
        assert np.abs(t - ref).max() < 1e-10 * max(1.0, np.abs(ref).max())


def test_list_robots():
    names = list_robots()
    for required in (
        "puma560",
        "ur3",
        "ur5",
        "ur10",
        "panda",
        "z1",
        "xarm7",
        "so101",
        "kinova",
        "talos_left_arm",
        "baxter_left_arm",
    ):
        assert required in names
    assert load_robot("panda").n_joints == 7  # the two prismatic fingers dropped
    baxter = load_robot("baxter_left_arm")  # head, grippers and right arm locked
    assert baxter.joint_names == [f"left_{j}" for j in "s0 s1 e0 e1 w0 w1 w2".split()]


def test_reduced_puma_equals_full_with_distal_joints_at_rest():
    r4 = load_robot("puma560", n_joints=4)
    r6 = load_robot("puma560")
    X4, tau4 = make_inverse_dynamics(r4, 30, random_state=0)
    z = np.zeros((30, 2))
    X6 = np.hstack([X4[:, :4], z, X4[:, 4:8], z, X4[:, 8:], z])
    assert np.abs(r6.inverse_dynamics(X6)[:, :4] - tau4).max() < 1e-12
    assert (
        np.abs(
            r4.forward_kinematics(X4[:, :4]) - r6.forward_kinematics(X6[:, :6])
        ).max()
        < 1e-14
    )


def test_payload_equals_body_added_by_hand():
    tool = dict(mass=2.5, com=[0.2, 0.0, 0.0])
    robot = load_robot("puma560", n_joints=4, payload=tool)
    # by hand: the 6-joint model, a body on joint 4 at the link-4 DH frame
    r6 = load_robot("puma560")
    model = r6.model.copy()
    X4 = model.frames[model.getFrameId("link4", pin.FrameType.BODY)].placement
    model.appendBodyToJoint(
        4,
        X4.act(pin.Inertia(2.5, np.array([0.2, 0, 0]), np.zeros((3, 3)))),
        pin.SE3.Identity(),
    )
    data = model.createData()
    X, tau = make_inverse_dynamics(robot, 20, random_state=2)
    for x, t in zip(X, tau):
        q = np.r_[x[:4], 0, 0]
        v = np.r_[x[4:8], 0, 0]
        a = np.r_[x[8:], 0, 0]
        assert np.abs(pin.rnea(model, data, q, v, a)[:4] - t).max() < 1e-12
    # and it changes the torques
    assert (
        np.abs(load_robot("puma560", n_joints=4).inverse_dynamics(X) - tau).max() > 1.0
    )


def test_payload_gravity_closed_form_on_ur5():
    """A point mass on the last link adds m g^T J_p(q) to the gravity torques."""
    base = load_robot("ur5", n_joints=3)
    robot = load_robot("ur5", n_joints=3, payload=dict(mass=1.5, com=[0.0, 0.0, 0.0]))
    Q = np.random.default_rng(0).uniform(-3, 3, (10, 3))
    fid = base.model.frames[
        [
            i
            for i, f in enumerate(base.model.frames)
            if f.parentJoint == 3 and f.type == pin.FrameType.BODY
        ][0]
    ].name
    J = base.frame_jacobian(Q, fid)[:, :3]
    expected = base.gravity(Q) + 1.5 * 9.81 * J[:, 2, :]
    assert np.abs(robot.gravity(Q) - expected).max() < 1e-10


def test_noise_statistics_and_reproducibility():
    robot = load_robot("puma560", n_joints=4)
    X0, y0 = make_inverse_dynamics(robot, 3000, random_state=7)
    X1, y1 = make_inverse_dynamics(robot, 3000, noise=0.05, random_state=7)
    assert np.array_equal(X0, X1)  # noise does not change X
    std = (y1 - y0).std(axis=0)
    expected = 0.05 * (y0.max(0) - y0.min(0))
    assert np.all(np.abs(std / expected - 1) < 0.1)
    X2, y2 = make_inverse_dynamics(robot, 3000, noise=0.05, random_state=7)
    assert np.array_equal(y1, y2)
    Q0, P0 = make_forward_kinematics(robot, 2000, random_state=3)
    Q1, P1 = make_forward_kinematics(robot, 2000, noise=0.02, random_state=3)
    assert np.array_equal(Q0, Q1)
    s = (P1 - P0).std(0) / (0.02 * (P0.max(0) - P0.min(0)))
    assert np.all(np.abs(s - 1) < 0.1)


def test_column_order_and_ranges():
    robot = load_robot("puma560", n_joints=4)
    X, y = make_inverse_dynamics(
        robot,
        500,
        q_range=(-0.5, 0.25),
        qd_range=0.1,
        qdd_range=np.c_[-np.ones(4), 2 * np.ones(4)],
        random_state=0,
    )
    q, qd, qdd = X[:, :4], X[:, 4:8], X[:, 8:]
    assert q.min() >= -0.5 and q.max() <= 0.25 and q.min() < -0.45
    assert np.abs(qd).max() <= 0.1 and np.abs(qd).max() > 0.09
    assert qdd.min() >= -1 and qdd.max() <= 2 and qdd.max() > 1.9
    assert np.abs(robot.inverse_dynamics(X) - y).max() == 0
    lim = sample_ranges("limits", 4, robot=robot)
    assert np.allclose(lim, np.c_[robot.lower, robot.upper])
    assert np.allclose(sample_ranges(0.3, 2), [[-0.3, 0.3], [-0.3, 0.3]])


def test_paper_regions():
    train, test = paper_regions(4)
    assert np.allclose(train, np.radians([[-45, 45]] * 4))
    vol = lambda r: np.prod(r[:, 1] - r[:, 0])  # noqa: E731
    assert np.isclose(vol(test) / vol(train), 16)
    train3, test3 = paper_regions(3, center=[0, 1, 0])
    assert np.isclose(vol(test3) / vol(train3), 16)
    assert np.allclose(test3.mean(1), [0, 1, 0])


def test_figure_eight_traces_eq_10():
    robot = load_robot("puma560", n_joints=4, payload=dict(mass=2.5, com=[0.2, 0, 0]))
    t, X, y = figure_eight(robot)
    assert t.shape == (42,) and X.shape == (42, 12) and y.shape == (42, 4)
    alpha = np.linspace(-2 * np.pi, 2 * np.pi, 42)
    d1 = 0.67183
    expected = np.c_[
        0.4 * np.sin(alpha), -0.5 * np.ones(42), 0.4 * np.cos(alpha / 2) + 0.2 + d1
    ]
    P = robot.forward_kinematics(X[:, :4], "link4")
    assert np.abs(P - expected).max() < 1e-4
    assert np.abs(robot.inverse_dynamics(X) - y).max() == 0
    assert np.ptp(X[:, 3]) > 0.5  # joint 4 moves on its own


def test_figure_eight_on_the_panda_scaled_by_other_joints():
    """The Panda traces the curve at 0.6 of its size with joints 1, 2, 4
    (Pinocchio's forward kinematics of its end frame); the other joints move
    about their centres; the velocities are the positions' derivatives."""
    robot = load_robot("panda")
    kw = dict(
        origin=(0.2, -0.1, 0.35),
        scale=0.6,
        ik_joints=(0, 1, 3),
        q_init=(-0.8, 0.3, -1.8),
        wrist_center=(0.0, 0.0, 1.8, 0.8),
        wrist_amplitude=0.3,
    )
    t, X, y = figure_eight(robot, n_samples=401, n_dense=4, **kw)
    alpha = np.linspace(-2 * np.pi, 2 * np.pi, 401)
    expected = 0.6 * np.c_[
        0.4 * np.sin(alpha), -0.5 * np.ones(401), 0.4 * np.cos(alpha / 2) + 0.2
    ] + [0.2, -0.1, 0.35]
    P = robot.forward_kinematics(X[:, :7])
    assert np.abs(P - expected).max() < 1e-9
    q = X[:, :7]
    assert np.all((q >= robot.lower) & (q <= robot.upper))
    free = q[:, [2, 4, 5, 6]]
    assert np.allclose(free.mean(0), [0, 0, 1.8, 0.8], atol=0.01)
    dt = t[1] - t[0]
    fd = (q[2:] - q[:-2]) / (2 * dt)
    assert np.abs(fd - X[1:-1, 7:14]).max() < 1e-2 * np.abs(X[:, 7:14]).max()
    with pytest.raises(ValueError, match="3 distinct joints"):
        figure_eight(robot, ik_joints=(0, 1, 1))
    with pytest.raises(ValueError, match="wrist_center must have 4 values"):
        figure_eight(robot, ik_joints=(0, 1, 3), wrist_center=(0.0,))


def test_figure_eight_derivatives_consistent():
    robot = load_robot("puma560", n_joints=4)
    t, X, _ = figure_eight(robot, n_samples=2001, n_dense=2)
    dt = t[1] - t[0]
    q, qd, qdd = X[:, :4], X[:, 4:8], X[:, 8:]
    fd_qd = (q[2:] - q[:-2]) / (2 * dt)
    fd_qdd = (qd[2:] - qd[:-2]) / (2 * dt)
    assert np.abs(fd_qd - qd[1:-1]).max() < 1e-3 * np.abs(qd).max()
    assert np.abs(fd_qdd - qdd[1:-1]).max() < 1e-3 * np.abs(qdd).max()
    _, _, ddx = figure_eight_point(0.0)
    assert np.allclose(ddx, [0, 0, -0.1])


def test_bad_arguments(tmp_path, capfd):
    with pytest.raises(ValueError, match="Unknown robot"):
        load_robot("r2d2")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_robot(str(tmp_path / "missing.urdf"))
    bad = tmp_path / "bad.urdf"
    bad.write_text('<robot name="x"><link name="a"/>')  # unterminated XML
    capfd.readouterr()
    with pytest.raises(ValueError, match="Could not read the URDF file .*parser"):
        load_robot(str(bad))
    assert capfd.readouterr().err == ""  # urdfdom's message is in the error
    with pytest.raises(ValueError, match="n_joints=7 is out of range"):
        load_robot("puma560", n_joints=7)
    with pytest.raises(ValueError, match="n_joints=0 is out of range"):
        load_robot("ur5", n_joints=0)
    robot = load_robot("puma560", n_joints=2)
    with pytest.raises(ValueError, match="6 columns"):
        robot.inverse_dynamics(np.zeros((1, 5)))
    with pytest.raises(ValueError, match="q_range"):
        make_inverse_dynamics(robot, 3, q_range=[1, 2, 3])
    with pytest.raises(ValueError, match="noise"):
        make_inverse_dynamics(robot, 3, noise=-1)
    with pytest.raises(ValueError, match="frame"):
        robot.forward_kinematics(np.zeros((1, 2)), "nope")
    with pytest.raises(ValueError, match="payload"):
        load_robot("puma560", payload=dict(com=[0, 0, 0]))
    urdf = tmp_path / "slider.urdf"
    urdf.write_text(
        """<robot name="slider">
  <link name="base"/><link name="l1"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="slide" type="prismatic"><parent link="base"/><child link="l1"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="turn" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""
    )
    with pytest.raises(ValueError, match="'slide'.*inside the chain"):
        load_robot(str(urdf))


def test_any_urdf_path():
    path = example_robot_data_dir() / "ur_description/urdf/ur3_robot.urdf"
    robot = load_robot(str(path), n_joints=3)
    ref = load_robot("ur3", n_joints=3)
    X, tau = make_inverse_dynamics(ref, 5, random_state=0)
    assert np.abs(robot.inverse_dynamics(X) - tau).max() == 0


def test_friction_torque_and_its_deprecated_name():
    """``Robot.friction_torque`` is viscous plus signed Coulomb friction
    (closed form from the robot's coefficients); the old name warns and
    gives the same."""
    robot = load_robot("puma560", n_joints=3, friction=True)
    qd = np.array([[0.5, -0.2, 0.0], [-1.0, 0.3, 2.0]])
    coul = np.where(
        qd > 0, robot.coulomb[:, 0], np.where(qd < 0, robot.coulomb[:, 1], 0.0)
    )
    np.testing.assert_allclose(robot.friction_torque(qd), robot.viscous * qd + coul)
    with pytest.warns(FutureWarning, match="friction_torque"):
        old = robot.friction(qd)
    np.testing.assert_array_equal(old, robot.friction_torque(qd))


def test_robot_pickles_through_pinocchios_serialisation():
    """A robot (payload, armature, friction) pickles as Pinocchio's text
    serialisation and computes the same torques after; the state of earlier
    files, holding the model object itself, loads too."""
    import pickle

    robot = load_robot(
        "puma560",
        n_joints=3,
        payload=dict(mass=2.5, com=[0.2, 0, 0]),
        armature=True,
        friction=True,
    )
    X, _ = make_inverse_dynamics(robot, 20, random_state=0)
    state = robot.__getstate__()
    assert isinstance(state["model"], str)
    back = pickle.loads(pickle.dumps(robot))
    assert back.model == robot.model
    np.testing.assert_array_equal(back.inverse_dynamics(X), robot.inverse_dynamics(X))
    old = dict(state, model=robot.model)
    again = object.__new__(type(robot))
    again.__setstate__(old)
    np.testing.assert_array_equal(again.inverse_dynamics(X), robot.inverse_dynamics(X))
