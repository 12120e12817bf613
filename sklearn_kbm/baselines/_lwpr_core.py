"""The LWPR algorithm for one output (Vijayakumar, D'Souza & Schaal, 2005).

Receptive fields (RFs) with a Gaussian kernel ``w = exp(-1/2 (x-c)^T D (x-c))``,
``D = M^T M``; inside each RF, incremental partial least squares (PLS) with
forgetting; ``D`` adapted by gradient descent on the penalised leave-one-out
cost (with optional incremental delta-bar-delta meta-learning of the rates).
The update rules and safety heuristics follow the authors' reference library
(LWPR 1.2, Klanke & Vijayakumar); this is an independent implementation.
"""

from __future__ import annotations

import numpy as np

CUTOFF = 0.001  # activations below this neither update nor predict


class Options:
    """Constants of one LWPR model (already in normalised input units)."""

    def __init__(
        self,
        d,
        *,
        init_D,
        init_alpha,
        w_gen,
        w_prune,
        penalty,
        diag_only,
        update_D,
        meta,
        meta_rate,
        init_lambda,
        final_lambda,
        tau_lambda,
        init_S2,
        add_threshold,
    ):
        self.d = d
        self.init_D = init_D
        # upper-triangular M with M^T M = D (Cholesky factor)
        self.init_M = np.linalg.cholesky(init_D).T
        self.init_alpha = np.full((d, d), float(init_alpha))
        self.w_gen, self.w_prune = w_gen, w_prune
        self.penalty = penalty
        self.diag_only, self.update_D, self.meta = diag_only, update_D, meta
        self.meta_rate = meta_rate
        self.init_lambda, self.final_lambda, self.tau_lambda = (
            init_lambda,
            final_lambda,
            tau_lambda,
        )
        self.init_S2, self.add_threshold = init_S2, add_threshold
        self.triu = np.triu(np.ones((d, d), dtype=bool))


class ReceptiveField:
    """State of one receptive field; ``R = d`` projection slots, ``n_reg`` used."""

    def __init__(self, opt: Options, x, y, template=None):
        d = opt.d
        self.opt = opt
        R = d
        if template is None:
            self.n_reg = 2 if d > 1 else 1
            self.D = opt.init_D.copy()
            self.M = opt.init_M.copy()
            self.alpha = opt.init_alpha.copy()
            self.beta0 = float(y)
        else:
            self.n_reg = template.n_reg
            self.D = template.D.copy()
            self.M = template.M.copy()
            self.alpha = template.alpha.copy()
            self.beta0 = template.beta0
        self.b = np.log(self.alpha + 1e-10)
        self.h_meta = np.zeros((d, d))
        self.c = np.array(x, dtype=float)
        self.mean_x = np.zeros(d)
        self.var_x = np.zeros(d)
        self.U = np.eye(R, d)
        self.P = np.eye(R, d)
        self.beta = np.zeros(R)
        self.SXresYres = np.zeros((R, d))
        self.SSXres = np.zeros((R, d))
        self.SSs2 = np.full(R, opt.init_S2)
        self.SSYres = np.zeros(R)
        self.sum_w = np.full(R, 1e-10)
        self.n_data = np.full(R, 1e-10)
        self.lam = np.full(R, opt.init_lambda)
        self.sum_e_cv2 = np.zeros(R)
        self.H = np.zeros(R)
        self.r = np.zeros(R)
        self.s = np.zeros(R)
        self.sum_e2 = 0.0
        self.SSp = 0.0
        self.trustworthy = False

    # -------------------------------------------------------------- pieces
    def _project(self, xc, n):
        """PLS projections ``s_0..s_{n-1}`` of a centred input."""
        s = np.zeros(n)
        xu = xc.copy()
        for j in range(n):
            s[j] = self.U[j] @ xu
            xu -= self.P[j] * s[j]
        return s

    def _n_pred(self):
        """Projections used for prediction: the last one only once it has seen
        more than 2 d samples."""
        nr = self.n_reg
        return nr if self.n_data[nr - 1] > 2 * self.opt.d else nr - 1

    def update(self, x, y, w, dwdq, ddwdqdq):
        opt = self.opt
        d = opt.d
        nr = self.n_reg
        # weighted means with forgetting
        swl = self.sum_w[0] * self.lam[0]
        inv = 1.0 / (swl + w)
        self.mean_x = (swl * self.mean_x + w * x) * inv
        xmz = x - self.mean_x
        self.var_x = (swl * self.var_x + w * xmz**2) * inv
        self.beta0 = (swl * self.beta0 + w * y) * inv
        ymz = y - self.beta0
        # --- regression: residual projections with the current U, P
        xres = np.empty((nr, d))
        s = np.empty(nr)
        xr = xmz.copy()
        for j in range(nr):
            xres[j] = xr
            s[j] = self.U[j] @ xr
            xr = xr - self.P[j] * s[j]
        yres = np.cumsum(self.beta[:nr] * s)
        lam = self.lam[:nr]
        self.sum_w[:nr] = self.sum_w[:nr] * lam + w
        e_cv = ymz - yres
        ytarget = np.concatenate([[ymz], e_cv[:-1]])
        lam_slow = 0.9 + 0.1 * lam
        self.SXresYres[:nr] = (
            self.SXresYres[:nr] * lam_slow[:, None] + (w * ytarget)[:, None] * xres
        )
        norms = np.sqrt(np.sum(self.SXresYres[:nr] ** 2, axis=1))
        ok = norms**2 > 1e-24
        self.U[:nr][ok] = self.SXresYres[:nr][ok] / norms[ok, None]
        ws = w * s
        self.SSs2[:nr] = lam * self.SSs2[:nr] + s * ws
        self.SSYres[:nr] = lam * self.SSYres[:nr] + ytarget * ws
        self.SSXres[:nr] = lam[:, None] * self.SSXres[:nr] + ws[:, None] * xres
        self.beta[:nr] = self.SSYres[:nr] / self.SSs2[:nr]
        self.P[:nr] = self.SSXres[:nr] / self.SSs2[:nr, None]
        self.SSp = lam[-1] * self.SSp + np.sum(ws**2 / self.SSs2[:nr])
        s = self._project(xmz, nr)
        self.s[:nr] = s
        if self.n_data[nr - 1] > 2 * d:
            ypred = self.beta[:nr] @ s
            e_cv_R = e_cv[nr - 1]
        elif nr >= 2:
            ypred = self.beta[: nr - 1] @ s[: nr - 1]
            e_cv_R = e_cv[nr - 2]
        else:
            ypred, e_cv_R = 0.0, ymz
        e = ymz - ypred
        if self.n_data[0] * (1.0 - self.lam[0]) > 0.1:
            self.sum_e2 = self.sum_e2 * lam[-1] + w * e * e
            self.sum_e_cv2[:nr] = self.sum_e_cv2[:nr] * lam + w * e_cv**2
        if self.n_data[0] > 2 * d:
            self.trustworthy = True
        if opt.update_D:
            self._update_metric(x, w, dwdq, ddwdqdq, e_cv_R, e)
        self._maybe_add_projection()
        nr = self.n_reg
        self.n_data[:nr] = self.n_data[:nr] * self.lam[:nr] + 1
        self.lam[:nr] = opt.tau_lambda * self.lam[:nr] + opt.final_lambda * (
            1 - opt.tau_lambda
        )

    def _update_metric(self, x, w, dwdq, ddwdqdq, e_cv, e):
        opt = self.opt
        d = opt.d
        nr = self.n_reg
        penalty = opt.penalty / d
        ok = self.n_data[:nr] * (1.0 - self.lam[0]) > 0.1
        if not ok[0]:
            return
        s, SSs2 = self.s[:nr], self.SSs2[:nr]
        h = w * np.sum(np.where(ok, s**2 / SSs2, 0.0))
        W = self.sum_w[0]
        if nr == 1:
            E = self.sum_e_cv2[0]
        else:
            E = (
                self.sum_e_cv2[nr - 1]
                if self.n_data[nr - 1] > 2 * d
                else self.sum_e_cv2[nr - 2]
            )
        trans = min((self.sum_e2 / (E + 1e-10)) ** 4, 1.0)
        Ps = np.where(ok, s / SSs2, 0.0)
        Pse = e * Ps
        H, r = self.H[:nr], self.r[:nr]
        dJ1dw = (-E / W + e_cv**2 - np.sum(2 * Pse * H + 2 * Ps**2 * r)) / W
        wW = w / W
        dx = x - self.c
        M, D = self.M, self.D
        pen2 = 2 * penalty
        if opt.diag_only:
            mdiag = np.diag(M)
            aux = 2.0 * mdiag
            dqdM = dx**2 * aux
            dwdM = dqdM * dwdq
            dJ2dM = pen2 * np.diag(D) * aux
            if opt.meta:
                ddwdMdM = ddwdqdq * dqdM**2 + 2 * dwdq * dx**2
                ddJ2dMdM = pen2 * (2 * np.diag(D) + aux**2)
            mask = np.eye(d, dtype=bool)
            full = lambda v: np.diag(v)  # noqa: E731
        else:
            mask = opt.triu
            # dq/dM_nm = 2 dx_m sum_{i>=n} dx_i M_ni  (M upper triangular, rows n)
            Mdx = M @ dx  # (M dx)_n = sum_i M_ni dx_i (only i >= n are non-zero)
            dqdM = 2.0 * np.outer(Mdx, dx)
            dwdM = dqdM * dwdq
            dJ2dM = 2.0 * pen2 * (M @ D)  # sum_i M_ni D_im
            if opt.meta:
                ddwdMdM = ddwdqdq * dqdM**2 + 2 * dwdq * dx[None, :] ** 2
                rowsq = np.sum(M**2, axis=1)
                ddJ2dMdM = 2.0 * pen2 * (np.diag(D)[None, :] + rowsq[:, None] + M**2)
            full = lambda v: v  # noqa: E731
        dJdM = wW * dJ2dM + dwdM * dJ1dw
        if opt.meta:
            sPse = np.sum(s * Pse)
            ddJ1dwdw = 2.0 * (e**2 * h / w - e_cv**2 / W) + E / W**2
            ddJ1dwdw += np.sum(4.0 * (Pse / W + Ps * sPse) * H)
            ddJ1dwdw /= W
            ddJdMdM = wW * ddJ2dMdM + ddwdMdM * dJ1dw + dwdM**2 * ddJ1dwdw
            hm = self.h_meta if not opt.diag_only else np.diag(self.h_meta)
            bm = self.b if not opt.diag_only else np.diag(self.b)
            step = np.clip(opt.meta_rate * trans * dJdM * hm, -0.1, 0.1)
            bm = np.clip(bm - step, -10.0, 10.0)
            am = np.exp(bm)
            decay = np.maximum(1.0 - am * ddJdMdM * trans, 0.0)
            hm = hm * decay - am * trans * dJdM
            self.b = np.where(mask, full(bm), self.b)
            self.alpha = np.where(mask, full(am), self.alpha)
            self.h_meta = np.where(mask, full(hm), self.h_meta)
        alpha = self.alpha if not opt.diag_only else np.diag(self.alpha)
        maxM = np.abs(M[mask]).max()
        delta = alpha * trans * dJdM
        too_big = delta > 0.1 * maxM
        if opt.diag_only:
            new_alpha = np.where(too_big, 0.5 * alpha, alpha)
            mnew = np.where(too_big, mdiag, mdiag - delta)
            np.fill_diagonal(self.alpha, new_alpha)
            self.M = np.diag(mnew)
            self.D = np.diag(mnew**2)
        else:
            upd = mask & ~too_big
            self.alpha = np.where(mask & too_big, 0.5 * self.alpha, self.alpha)
            self.M = np.where(upd, M - delta, M)
            self.D = self.M.T @ self.M
        okr = ok
        self.H[:nr] = np.where(
            okr, self.lam[:nr] * H + (w / (1 - h)) * s * e_cv * trans, H
        )
        self.r[:nr] = np.where(
            okr, self.lam[:nr] * r + (w**2 * e_cv**2 / (1 - h)) * s**2 * trans, r
        )

    def _maybe_add_projection(self):
        opt = self.opt
        nr = self.n_reg
        if nr >= opt.d or nr < 2:
            return
        mse = self.sum_e_cv2[nr - 1] / self.sum_w[nr - 1] + 1e-10
        mse_prev = self.sum_e_cv2[nr - 2] / self.sum_w[nr - 2] + 1e-10
        if (
            mse < opt.add_threshold * mse_prev
            and self.n_data[nr - 1] > 0.99 * self.n_data[0]
            and self.n_data[nr - 1] * (1.0 - self.lam[nr - 1]) > 0.5
        ):
            self.SSs2[nr] = opt.init_S2
            self.U[nr] = 0.0
            self.U[nr, nr] = 1.0
            self.P[nr] = 0.0
            self.P[nr, nr] = 1.0
            self.sum_w[nr] = 1e-10
            self.n_data[nr] = 0.0
            self.lam[nr] = opt.init_lambda
            self.n_reg = nr + 1
            self.SSp = 0.0

    def predict_many(self, Xn, w):
        """Local predictions ``beta0 + sum_j beta_j s_j(x - mean_x)`` for rows of Xn."""
        nr = self._n_pred()
        xu = Xn - self.mean_x
        out = np.full(len(Xn), self.beta0)
        for j in range(nr):
            sj = xu @ self.U[j]
            out += self.beta[j] * sj
            xu = xu - np.outer(sj, self.P[j])
        return out


class LWPRSubmodel:
    """All receptive fields of one output, with stacked centres and metrics for
    vectorised activations."""

    def __init__(self, opt: Options):
        self.opt = opt
        self.rfs: list[ReceptiveField] = []
        self.n_pruned = 0

    def _activations(self, x):
        if not self.rfs:
            return np.zeros(0)
        C = np.array([rf.c for rf in self.rfs])
        Ds = np.array([rf.D for rf in self.rfs])
        dx = x - C
        dist = np.einsum("ki,kij,kj->k", dx, Ds, dx)
        return np.exp(-0.5 * dist)

    def update(self, x, y):
        opt = self.opt
        w_all = self._activations(x)
        if w_all.size:
            order = np.argsort(w_all)[::-1]
            ind_max = order[0]
            w_max = w_all[ind_max]
            ind_sec = order[1] if w_all.size > 1 else -1
            w_sec = w_all[ind_sec] if ind_sec >= 0 else 0.0
        else:
            ind_max, w_max, ind_sec, w_sec = -1, 0.0, -1, 0.0
        for k in np.flatnonzero(w_all > CUTOFF):
            w = w_all[k]
            self.rfs[k].update(x, y, w, -0.5 * w, 0.25 * w)
        if w_max <= opt.w_gen:
            template = None
            if (
                ind_max >= 0
                and w_max > 0.1 * opt.w_gen
                and self.rfs[ind_max].trustworthy
            ):
                template = self.rfs[ind_max]
            self.rfs.append(ReceptiveField(opt, x, y, template))
        elif w_sec > opt.w_prune:
            a, b = self.rfs[ind_max], self.rfs[ind_sec]
            prune = ind_max if np.trace(a.D) < np.trace(b.D) else ind_sec
            self.rfs[prune] = self.rfs[-1]
            self.rfs.pop()
            self.n_pruned += 1

    def predict(self, Xn):
        """Activation-weighted mean of the trustworthy RFs' local models."""
        num = np.zeros(len(Xn))
        den = np.zeros(len(Xn))
        for rf in self.rfs:
            if not rf.trustworthy:
                continue
            dx = Xn - rf.c
            w = np.exp(-0.5 * np.einsum("mi,ij,mj->m", dx, rf.D, dx))
            use = w > CUTOFF
            if not use.any():
                continue
            num[use] += w[use] * rf.predict_many(Xn[use], w[use])
            den[use] += w[use]
        return np.divide(num, den, out=np.zeros_like(num), where=den > 0)
