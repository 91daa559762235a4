"""A block-structured NLP for CasADi/IPOPT with hand-assembled derivatives.

Why: a multiple-shooting OCP is a sum of many small identical pieces (one RK4
interval, one disc pair at one node, ...). Letting ``nlpsol`` differentiate the
whole SX graph costs ~12 ms per RK4 interval (the Hessian's sparsity and colouring
on a huge graph), i.e. seconds to tens of seconds for the multi-agent problem.
Here each *block type* (a small SX Function of its own variables z, global
parameters q and numeric data d) is differentiated once; its value, Jacobian,
gradient and Lagrangian Hessian are then evaluated for all its instances with
``map`` on SX (inlined, so IPOPT still gets plain SX functions, which evaluate
~2.5x faster than MX graphs) and scattered into the global sparse matrices with
numpy-computed index maps. Build time becomes ~0.5 ms per interval.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ompl_mamp import budget


@dataclass
class BlockType:
    """g(z, q, d) (constraint rows) and/or f(z, q, d) (cost) of one small piece."""

    name: str
    nz: int
    nq: int
    nd: int
    g: ca.SX | None  # (ng, 1) expression in the symbols below
    f: ca.SX | None  # scalar cost expression
    z: ca.SX = field(repr=False, default=None)
    q: ca.SX = field(repr=False, default=None)
    d: ca.SX = field(repr=False, default=None)

    @classmethod
    def create(cls, name: str, nz: int, nq: int, nd: int, fun) -> BlockType:
        """``fun(z, q, d) -> (g or None, f or None)`` on SX symbols."""
        z, q, d = ca.SX.sym("z", nz), ca.SX.sym("q", nq), ca.SX.sym("d", nd)
        g, f = fun(z, q, d)
        return cls(name, nz, nq, nd, None if g is None else ca.vec(ca.SX(g)), None if f is None else ca.SX(f), z, q, d)

    @property
    def ng(self) -> int:
        return 0 if self.g is None else int(self.g.numel())


@dataclass
class _Group:
    btype: BlockType
    zidx: np.ndarray  # (K, nz) indices into w
    qidx: np.ndarray  # (K, nq) indices into p
    data: np.ndarray  # (K, nd)
    row0: int  # first row in g


class BlockNLP:
    """Collect block instances, then build an IPOPT solver with assembled derivatives."""

    def __init__(self, nw: int, npar: int, mx: bool = True):
        self.nw, self.npar, self.mx = nw, npar, mx
        self.groups: list[_Group] = []
        self.ng = 0

    def add(self, btype: BlockType, zidx, qidx=None, data=None) -> slice:
        """Add K instances; returns the slice of their rows in g (block-major)."""
        zidx = np.asarray(zidx, dtype=np.int64).reshape(-1, btype.nz)
        k = len(zidx)
        qidx = np.zeros((k, 0), np.int64) if qidx is None else np.asarray(qidx, np.int64).reshape(k, btype.nq)
        data = np.zeros((k, 0)) if data is None else np.asarray(data, float).reshape(k, btype.nd)
        if k == 0:
            return slice(self.ng, self.ng)
        if np.any(np.sort(zidx, axis=1)[:, 1:] == np.sort(zidx, axis=1)[:, :-1]):
            raise ValueError(f"block {btype.name}: a variable appears twice in one instance")
        self.groups.append(_Group(btype, zidx, qidx, data, self.ng))
        rows = slice(self.ng, self.ng + k * btype.ng)
        self.ng += k * btype.ng
        return rows

    # -- assembly -------------------------------------------------------------
    def _functions(self, bt: BlockType) -> dict[str, ca.Function]:
        """Value, Jacobian, gradient and Lagrangian-Hessian nonzeros of one block type."""
        args = [bt.z, bt.q, bt.d]
        out: dict[str, ca.Function] = {}
        out["_Jsp"] = out["_gsp"] = out["_Hsp"] = None
        lam, sig = ca.SX.sym("lam", bt.ng), ca.SX.sym("sig")
        lag = 0
        if bt.g is not None:
            out["g"] = ca.Function(f"{bt.name}_g", args, [bt.g])
            Jb = ca.jacobian(bt.g, bt.z)
            if Jb.nnz():
                out["J"] = ca.Function(f"{bt.name}_J", args, [ca.vertcat(*Jb.nonzeros())])
                out["_Jsp"] = Jb.sparsity()
            lag = ca.dot(lam, bt.g)
        if bt.f is not None:
            out["f"] = ca.Function(f"{bt.name}_f", args, [bt.f])
            gb = ca.gradient(bt.f, bt.z)
            if gb.nnz():
                out["gf"] = ca.Function(f"{bt.name}_gf", args, [ca.vertcat(*gb.nonzeros())])
                out["_gsp"] = gb.sparsity()
            lag = lag + sig * bt.f
        if not isinstance(lag, int):
            Hb = ca.hessian(lag, bt.z)[0]
            if Hb.nnz():
                out["H"] = ca.Function(f"{bt.name}_H", args + [sig, lam], [ca.vertcat(*Hb.nonzeros())])
                out["_Hsp"] = Hb.sparsity()
        return out

    def build(self, options: dict, jit: bool = False) -> tuple[ca.Function, dict]:
        """The nlpsol and plain functions (f, g) for checks; ``jit`` compiles the block functions."""
        S = ca.MX if self.mx else ca.SX
        w, p = S.sym("w", self.nw), S.sym("p", self.npar)
        lam_f, lam_g = S.sym("lam_f"), S.sym("lam_g", self.ng)
        types = {}
        for grp in self.groups:
            types.setdefault(id(grp.btype), grp.btype)
        fns = {k: _function_cache(self, bt) for k, bt in types.items()}
        plain = fns  # differentiable SX versions: nlpsol's own (rarely used) derivatives need them
        if jit:
            from ompl_mamp.improve import jit as jitmod

            keys = [(k, n) for k, d in fns.items() for n, f in d.items() if not n.startswith("_")]
            comp = jitmod.compile_all([fns[k][n] for k, n in keys])
            fns = {k: dict(d) for k, d in fns.items()}
            for (k, n), f in zip(keys, comp):
                fns[k][n] = f
        g_parts, f_terms, g_plain, f_plain = [], [], [], []
        jr, jc, jv = [], [], []  # Jacobian triplets
        gr, gv = [], []  # gradient (with duplicates)
        hr, hc, hv = [], [], []  # Hessian upper-triangle triplets (with duplicates)
        for grp in self.groups:
            budget.check()  # the assembly of a large fleet's NLP takes seconds: stop at the deadline
            bt, k = grp.btype, len(grp.zidx)
            fn = fns[id(bt)]
            Z = ca.reshape(w[grp.zidx.ravel().tolist()], bt.nz, k)
            Q = ca.reshape(p[grp.qidx.ravel().tolist()], bt.nq, k) if bt.nq else S(0, k)
            D = ca.DM(grp.data.T) if bt.nd else ca.DM(0, k)
            if "g" in fn:
                g_parts.append(ca.vec(fn["g"].map(k)(Z, Q, D)))
                g_plain.append(ca.vec(plain[id(bt)]["g"].map(k)(Z, Q, D)))
            if "J" in fn:
                r, c = (np.array(a) for a in fn["_Jsp"].get_triplet())
                kk = np.arange(k)[:, None]
                jr.append((grp.row0 + kk * bt.ng + r[None, :]).ravel())
                jc.append(grp.zidx[:, c].ravel())
                jv.append(ca.vec(fn["J"].map(k)(Z, Q, D)))
            if "f" in fn:
                f_terms.append(ca.sum2(fn["f"].map(k)(Z, Q, D)))
                f_plain.append(ca.sum2(plain[id(bt)]["f"].map(k)(Z, Q, D)))
            if "gf" in fn:
                rows = np.array(fn["_gsp"].get_triplet()[0])
                gr.append(grp.zidx[:, rows].ravel())
                gv.append(ca.vec(fn["gf"].map(k)(Z, Q, D)))
            if "H" in fn:
                r, c = (np.array(a) for a in fn["_Hsp"].get_triplet())
                L = ca.reshape(lam_g[grp.row0 : grp.row0 + k * bt.ng], bt.ng, k) if bt.ng else S(0, k)
                vals = ca.vec(fn["H"].map(k)(Z, Q, D, ca.repmat(lam_f, 1, k), L))
                R, C = grp.zidx[:, r].ravel(), grp.zidx[:, c].ravel()
                keep = R <= C  # the block is symmetric: one triangle carries everything
                hr.append(R[keep])
                hc.append(C[keep])
                hv.append(vals[np.flatnonzero(keep).tolist()])
        g = ca.vertcat(*g_parts) if g_parts else S(0, 1)
        f = sum(f_terms[1:], f_terms[0]) if f_terms else S(0)
        J = _sparse(S, self.ng, self.nw, jr, jc, jv)
        grad = ca.densify(_sparse(S, self.nw, 1, gr, [np.zeros_like(a) for a in gr], gv))
        H = _sparse(S, self.nw, self.nw, hr, hc, hv)
        opts = dict(options)
        opts["grad_f"] = ca.Function("grad_f", [w, p], [f, grad], ["x", "p"], ["f", "grad_f_x"])
        opts["jac_g"] = ca.Function("jac_g", [w, p], [g, J], ["x", "p"], ["g", "jac_g_x"])
        opts["hess_lag"] = ca.Function(
            "hess_lag", [w, p, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]
        )
        g0 = ca.vertcat(*g_plain) if g_plain else S(0, 1)
        f0 = sum(f_plain[1:], f_plain[0]) if f_plain else S(0)
        budget.check()
        solver = ca.nlpsol("improve", "ipopt", {"x": w, "p": p, "f": f0, "g": g0}, opts)
        funcs = {"f": ca.Function("f", [w, p], [f]), "g": ca.Function("g", [w, p], [g])}
        return solver, funcs


_FN_CACHE: dict[int, tuple[BlockType, dict]] = {}


def _function_cache(nlp: BlockNLP, bt: BlockType) -> dict:
    """Derivative functions per block type object, made once (block types are long-lived)."""
    hit = _FN_CACHE.get(id(bt))
    if hit is None or hit[0] is not bt:
        budget.check()
        hit = (bt, nlp._functions(bt))
        _FN_CACHE[id(bt)] = hit
    return hit[1]


def _sparse(S, nrow: int, ncol: int, rows: list, cols: list, vals: list) -> ca.SX:
    """Sparse SX from triplets, summing duplicates (through a constant 0/1 matrix)."""
    if not rows:
        return S(ca.Sparsity(nrow, ncol))
    r = np.concatenate(rows).astype(np.int64)
    c = np.concatenate(cols).astype(np.int64)
    v = ca.vertcat(*vals)
    key = c * nrow + r  # column-major order, as CasADi stores nonzeros
    uniq, inv = np.unique(key, return_inverse=True)
    ur, uc = (uniq % nrow).astype(int), (uniq // nrow).astype(int)
    sp = ca.Sparsity.triplet(nrow, ncol, ur.tolist(), uc.tolist())
    if len(uniq) == len(key):
        order = np.argsort(key, kind="stable")
        nz = v[order.tolist()]
    else:
        A = ca.DM(ca.Sparsity.triplet(len(uniq), len(key), inv.tolist(), list(range(len(key)))), 1.0)
        nz = ca.mtimes(A, v)
    return S(sp, nz)
