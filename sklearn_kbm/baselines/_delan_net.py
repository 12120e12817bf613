"""The networks and the physics of Deep Lagrangian Networks, in JAX.

Written from Lutter, Ritter & Peters, "Deep Lagrangian Networks" (ICLR 2019)
and Lutter & Peters, "Combining physics and deep learning to learn
continuous-time dynamics models" (IJRR 2023): the Lagrangian
``L = qd^T M(q) qd / 2 - V(q)`` with ``M(q) = L(q) L(q)^T``, a lower-triangular
``L(q)`` whose diagonal is positive (softplus plus a shift), and the
Euler-Lagrange equation

    tau = M(q) qdd + dM/dt qd - d/dq (qd^T M(q) qd / 2) + dV/dq + tau_f(qd),

``dM/dt = sum_k dM/dq_k qd_k`` a Jacobian-vector product of ``M`` along
``qd``, the other derivatives gradients, all by automatic differentiation.

Parameters are a flat ``dict`` of arrays (``"L0_W"``, ``"L0_b"``, ...,
``"V0_W"``, ..., ``"friction"``); ``scales`` a ``dict`` of the fixed input and
output scales found from the training data. ``cfg = (n_joints, n_layers,
activation, friction)`` is static (hashable) for ``jax.jit``. Nothing here
imports JAX at import time of the package: the estimator imports this module
lazily.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

__all__ = [
    "ACTIVATIONS",
    "DIAGONAL_SHIFT",
    "init_params",
    "batched",
    "adam_step",
]

#: Shift added to the softplus of ``L``'s diagonal (in the scaled units of
#: ``L``): ``M`` is positive definite with eigenvalues at least of order
#: ``DIAGONAL_SHIFT**2 * min(scales["m"])``.
DIAGONAL_SHIFT = 1e-3

ACTIVATIONS = {
    "softplus": jax.nn.softplus,
    "tanh": jnp.tanh,
    "elu": jax.nn.elu,
    "relu": jax.nn.relu,
    "sin": jnp.sin,
}

_ADAM_B1, _ADAM_B2, _ADAM_EPS = 0.9, 0.999, 1e-8
#: The learning rate decays exponentially to this share of its start over
#: the training.
LR_FINAL_SHARE = 0.1


def init_params(rng, n_joints, n_units, n_layers, friction) -> dict:
    """Glorot-uniform weights, zero biases, a small output layer (numpy
    float64 arrays)."""
    n = n_joints
    n_out = {"L": n + n * (n - 1) // 2, "V": 1}
    p = {}
    for net, out in n_out.items():
        sizes = [n] + [n_units] * n_layers + [out]
        for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
            lim = np.sqrt(6.0 / (a + b))
            p[f"{net}{i}_W"] = rng.uniform(-lim, lim, size=(a, b))
            p[f"{net}{i}_b"] = np.zeros(b)
        # the output layer starts small: M near diag(scales["m"]) (the
        # softplus of 0.5413 is 1), V near constant
        p[f"{net}{n_layers}_W"] *= 0.1
    p[f"L{n_layers}_b"][:n] = 0.5413
    if friction:
        # softplus(-3) = 0.05 (in units of the scales): small at the start
        p["friction"] = np.full((n, 2), -3.0)
    return p


def _mlp(p, net, x, n_layers, act):
    for i in range(n_layers):
        x = act(x @ p[f"{net}{i}_W"] + p[f"{net}{i}_b"])
    return x @ p[f"{net}{n_layers}_W"] + p[f"{net}{n_layers}_b"]


def cholesky(p, s, q, cfg):
    """Lower-triangular ``L(q)`` of one sample ``q`` of shape (n,)."""
    n, n_layers, activation, _ = cfg
    x = (q - s["q_mean"]) / s["q_scale"]
    out = _mlp(p, "L", x, n_layers, ACTIVATIONS[activation])
    diag = jax.nn.softplus(out[:n]) + DIAGONAL_SHIFT
    rows, cols = np.tril_indices(n, -1)
    L = jnp.zeros((n, n), out.dtype).at[rows, cols].set(out[n:])
    L = L + jnp.diag(diag)
    # rows scaled per joint: M = D L L^T D, D = diag(sqrt(m)), still positive
    # definite, with each joint's inertia of the order of its torques
    return jnp.sqrt(s["m"])[:, None] * L


def mass(p, s, q, cfg):
    L = cholesky(p, s, q, cfg)
    return L @ L.T


def potential(p, s, q, cfg):
    _, n_layers, activation, _ = cfg
    x = (q - s["q_mean"]) / s["q_scale"]
    return s["v"] * _mlp(p, "V", x, n_layers, ACTIVATIONS[activation])[0]


def friction_coef(p, s):
    """Viscous and Coulomb coefficients per joint, (n, 2), nonnegative."""
    return jax.nn.softplus(p["friction"]) * s["f"]


def friction(p, s, qd, cfg):
    if not cfg[3]:
        return jnp.zeros_like(qd)
    c = friction_coef(p, s)
    return c[:, 0] * qd + c[:, 1] * jnp.sign(qd)


def gravity(p, s, q, cfg):
    return jax.grad(potential, argnums=2)(p, s, q, cfg)


def coriolis(p, s, q, qd, cfg):
    """``dM/dt qd - d/dq (qd^T M qd / 2)``: the velocity-product torques."""

    def m_of(x):
        return mass(p, s, x, cfg)

    dM = jax.jvp(m_of, (q,), (qd,))[1]

    def kinetic(x):
        return 0.5 * qd @ m_of(x) @ qd

    return dM @ qd - jax.grad(kinetic)(q)


def torque(p, s, q, qd, qdd, cfg):
    """Inverse dynamics of one sample: ``M qdd + c + g + tau_f``."""
    return (
        mass(p, s, q, cfg) @ qdd
        + coriolis(p, s, q, qd, cfg)
        + gravity(p, s, q, cfg)
        + friction(p, s, qd, cfg)
    )


def _torque_rows(p, s, X, cfg):
    n = cfg[0]
    return jax.vmap(lambda x: torque(p, s, x[:n], x[n : 2 * n], x[2 * n :], cfg))(X)


@partial(jax.jit, static_argnames=("what", "cfg"))
def batched(p, s, A, B, what, cfg):
    """One of the model's functions over rows: ``what`` in ``"torque"``
    (``A`` = X), ``"mass"``, ``"gravity"``, ``"potential"`` (``A`` = q),
    ``"coriolis"`` (``A`` = q, ``B`` = qd), ``"friction"`` (``A`` = qd)."""
    if what == "torque":
        return _torque_rows(p, s, A, cfg)
    if what == "coriolis":
        return jax.vmap(lambda q, qd: coriolis(p, s, q, qd, cfg))(A, B)
    if what == "friction":
        return jax.vmap(lambda qd: friction(p, s, qd, cfg))(A)
    fn = {"mass": mass, "gravity": gravity, "potential": potential}[what]
    return jax.vmap(lambda q: fn(p, s, q, cfg))(A)


def _loss(p, s, X, Y, weight_decay, cfg):
    """Mean squared torque error per joint over the torques' scale, plus the
    weight decay on the weight matrices."""
    err = (_torque_rows(p, s, X, cfg) - Y) / s["tau"]
    decay = sum(jnp.sum(v**2) for k, v in p.items() if k.endswith("_W"))
    return jnp.mean(err**2) + weight_decay * decay


@partial(jax.jit, static_argnames=("cfg",))
def loss(p, s, X, Y, cfg):
    """The data term of the loss (no weight decay)."""
    return _loss(p, s, X, Y, 0.0, cfg)


@partial(jax.jit, static_argnames=("cfg",))
def adam_step(p, m, v, s, X, Y, t, total, lr, weight_decay, cfg):
    """One Adam step on the minibatch ``X, Y`` (compiled once per batch shape
    and network, whatever the number of rows or epochs).

    ``t`` is the number of this step (1, 2, ...), ``total`` the steps of the
    whole training (the learning rate decays from ``lr`` to
    ``LR_FINAL_SHARE * lr`` over them). Returns the parameters, Adam's
    moments and the minibatch loss.
    """
    value, g = jax.value_and_grad(_loss)(p, s, X, Y, weight_decay, cfg)
    rate = lr * LR_FINAL_SHARE ** (t / total)
    tree = jax.tree_util.tree_map
    m = tree(lambda a, b: _ADAM_B1 * a + (1 - _ADAM_B1) * b, m, g)
    v = tree(lambda a, b: _ADAM_B2 * a + (1 - _ADAM_B2) * b**2, v, g)
    c1, c2 = 1 - _ADAM_B1**t, 1 - _ADAM_B2**t
    p = tree(
        lambda w, a, b: w - rate * (a / c1) / (jnp.sqrt(b / c2) + _ADAM_EPS), p, m, v
    )
    return p, m, v, value
