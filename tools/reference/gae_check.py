#!/usr/bin/python3
"""Independent float64 check of the C++ SMDP chunk GAE and two-hot value projection.

  gae_check.py --cases FILE.json [--tol 1e-9]
      Recompute every quantity from the definitions (literal sums, no recursion) and compare it
      with the case's "cpp" fields: PASS iff max |c - r| <= tol * max(1, |r|) elementwise.
      Also checks Proposition 1 (sum_k gamma^t_k R_k == sum_t gamma^t r_t) on the reference, and
      that every two-hot row (reference and cpp) sums to 1 and has expectation = clamped target.
      Exit 0 all PASS, 1 any FAIL, 2 malformed input (the message names the case and key).
  gae_check.py --make-selftest FILE.json [--seed N] [--tol 1e-9]
      Write a random case file (with edge cases) whose "cpp" fields come from a second,
      independent implementation (backward GAE recursion, searchsorted two-hot), then check it.

Definitions (chunk k starts at env step t_k and executes h_k steps, t_{k+1} = t_k + h_k):
  R_k     = sum_{j<h_k} gamma^j r_{t_k+j}
  delta_k = R_k + gamma^{h_k} V_{k+1} - V_k,  V_K = 0 if terminated else bootstrap
  A_k     = sum_{l>=k} (gamma lambda)^{t_l - t_k} delta_l,   G_k = V_k + A_k
  two-hot: clamp y to [v_min, v_max]; split mass between neighbouring atoms v_i <= y <= v_{i+1}
           ((v_{i+1}-y)/dz on v_i, (y-v_i)/dz on v_{i+1}); y on an atom -> one-hot.
"""
import argparse
import json
import sys

import numpy as np

GAE_VECTORS = ["chunk_rewards", "deltas", "advantages", "returns"]
GAE_SCALARS = ["discounted_chunk_sum", "discounted_step_sum"]


class Malformed(Exception):
    pass


# ----------------------------------------------------------------------------- reference (literal)

def ref_gae(gamma, lam, r, h, v, bootstrap, terminated):
    """All GAE quantities from the definitions, as plain loops / double sums."""
    K = len(h)
    t = [0] * K                                   # chunk start steps t_k
    for k in range(1, K):
        t[k] = t[k - 1] + h[k - 1]
    R = [sum(gamma ** j * r[t[k] + j] for j in range(h[k])) for k in range(K)]
    v_next = list(v[1:]) + [0.0 if terminated else bootstrap]
    delta = [R[k] + gamma ** h[k] * v_next[k] - v[k] for k in range(K)]
    gl = gamma * lam
    A = [sum(gl ** (t[l] - t[k]) * delta[l] for l in range(k, K)) for k in range(K)]
    G = [v[k] + A[k] for k in range(K)]
    return {
        "chunk_rewards": np.array(R), "deltas": np.array(delta),
        "advantages": np.array(A), "returns": np.array(G),
        "discounted_chunk_sum": np.float64(sum(gamma ** t[k] * R[k] for k in range(K))),
        "discounted_step_sum": np.float64(sum(gamma ** s * r[s] for s in range(len(r)))),
    }


def ref_two_hot(v_min, v_max, B, y):
    """Two-hot projection of one target by scanning the atom intervals."""
    atoms = np.linspace(v_min, v_max, B)          # endpoints exact: atoms[-1] == v_max
    y = min(max(y, v_min), v_max)
    p = np.zeros(B)
    for i in range(B):                            # exactly on an atom -> one-hot
        if y == atoms[i]:
            p[i] = 1.0
            return p
    for i in range(B - 1):
        if atoms[i] <= y <= atoms[i + 1]:
            dz = atoms[i + 1] - atoms[i]
            p[i] = (atoms[i + 1] - y) / dz
            p[i + 1] = (y - atoms[i]) / dz
            return p
    raise AssertionError("unreachable: clamped target outside support")


# ------------------------------------------------------------- second implementation (for selftest)

def alt_gae(gamma, lam, r, h, v, bootstrap, terminated):
    """Vectorised chunk rewards + backward GAE recursion A_k = delta_k + (gamma lam)^h_k A_{k+1}."""
    r, h, v = np.asarray(r, float), np.asarray(h, int), np.asarray(v, float)
    t = np.concatenate([[0], np.cumsum(h)[:-1]])
    step = np.arange(len(r))
    chunk_of_step = np.repeat(np.arange(len(h)), h)
    R = np.add.reduceat(gamma ** (step - t[chunk_of_step]) * r, t)
    v_next = np.append(v[1:], 0.0 if terminated else bootstrap)
    delta = R + gamma ** h * v_next - v
    A = np.zeros_like(delta)
    acc = 0.0
    for k in reversed(range(len(h))):
        acc = delta[k] + (gamma * lam) ** h[k] * acc
        A[k] = acc
    step_sum = 0.0
    for x in reversed(r):                         # Horner: r0 + g(r1 + g(r2 + ...))
        step_sum = x + gamma * step_sum
    return {"chunk_rewards": R, "deltas": delta, "advantages": A, "returns": v + A,
            "discounted_chunk_sum": float(np.dot(gamma ** t, R)), "discounted_step_sum": step_sum}


def alt_two_hot(v_min, v_max, B, targets):
    """Vectorised two-hot via searchsorted; returns (len(targets), B)."""
    atoms = np.linspace(v_min, v_max, B)
    y = np.clip(np.asarray(targets, float), v_min, v_max)
    lo = np.clip(np.searchsorted(atoms, y, side="right") - 1, 0, B - 2)
    w_hi = (y - atoms[lo]) / (atoms[lo + 1] - atoms[lo])
    p = np.zeros((len(y), B))
    rows = np.arange(len(y))
    p[rows, lo] = 1.0 - w_hi
    p[rows, lo + 1] += w_hi
    return p


def make_selftest(path, seed):
    rng = np.random.default_rng(seed)
    specs = [  # (gamma, lambda, horizons, terminated)
        (0.99, 0.95, [5], False),                 # single chunk, bootstrapped
        (0.99, 0.95, [3], True),                  # single chunk, terminated
        (0.97, 0.9, [1] * 12, True),              # h all 1 (plain per-step GAE)
        (0.97, 0.9, [1] * 12, False),
        (0.99, 0.95, [4] * 8, False),             # h all equal to c
        (0.99, 0.95, [4] * 8, True),
        (1.0, 1.0, [2, 7, 1, 3], True),           # undiscounted Monte Carlo
        (0.9, 0.0, [2, 5, 3, 1, 4], False),       # lambda = 0 -> one-step TD
    ]
    for _ in range(6):                            # random cases
        K = int(rng.integers(1, 15))
        specs.append((float(rng.uniform(0.8, 1.0)), float(rng.uniform(0.0, 1.0)),
                      rng.integers(1, 9, size=K).tolist(), bool(rng.integers(0, 2))))
    gae = []
    for gamma, lam, h, term in specs:
        case = {"gamma": gamma, "lambda": lam,
                "step_rewards": rng.normal(size=sum(h)).tolist(), "horizons": list(h),
                "values": rng.normal(scale=3.0, size=len(h)).tolist(),
                "bootstrap": float(rng.normal(scale=3.0)), "terminated": term}
        out = alt_gae(gamma, lam, case["step_rewards"], h, case["values"], case["bootstrap"], term)
        case["cpp"] = {k: np.asarray(out[k]).tolist() for k in GAE_VECTORS}
        case["cpp"].update({k: float(out[k]) for k in GAE_SCALARS})
        gae.append(case)

    two_hot = []
    for v_min, v_max, B in [(-10.0, 10.0, 51), (0.0, 1.0, 101), (-3.0, 5.0, 2), (-1.5, 2.5, 7)]:
        atoms = np.linspace(v_min, v_max, B)
        targets = ([v_min - 5.0, v_min - 1e-3, v_max + 1e-3, v_max + 7.0,   # clamped
                    v_min, v_max] +                                         # support endpoints
                    atoms[rng.integers(0, B, size=3)].tolist() +           # exactly on atoms
                    rng.uniform(v_min, v_max, size=8).tolist())            # interior
        two_hot.append({"v_min": v_min, "v_max": v_max, "atoms": B, "targets": targets,
                        "cpp": alt_two_hot(v_min, v_max, B, targets).tolist()})
    with open(path, "w") as f:
        json.dump({"gae": gae, "two_hot": two_hot}, f, indent=1)


# ------------------------------------------------------------------------------ input validation

def get(case, key, where, kind=None):
    if not isinstance(case, dict) or key not in case:
        raise Malformed(f"{where}: missing key '{key}'")
    x = case[key]
    if kind == "num" and (isinstance(x, bool) or not isinstance(x, (int, float))):
        raise Malformed(f"{where}: key '{key}' must be a number, got {x!r}")
    if kind == "bool" and not isinstance(x, bool):
        raise Malformed(f"{where}: key '{key}' must be true/false, got {x!r}")
    return x


def num_list(case, key, where, length=None):
    x = get(case, key, where)
    if not isinstance(x, list) or any(isinstance(e, bool) or not isinstance(e, (int, float))
                                      for e in x):
        raise Malformed(f"{where}: key '{key}' must be a list of numbers")
    if length is not None and len(x) != length:
        raise Malformed(f"{where}: key '{key}' has length {len(x)}, expected {length}")
    return [float(e) for e in x]


def parse_gae(case, where):
    gamma, lam = get(case, "gamma", where, "num"), get(case, "lambda", where, "num")
    h = get(case, "horizons", where)
    if not isinstance(h, list) or not h or any(type(e) is not int or e < 1 for e in h):
        raise Malformed(f"{where}: key 'horizons' must be a non-empty list of ints >= 1")
    K = len(h)
    r = num_list(case, "step_rewards", where, sum(h))
    v = num_list(case, "values", where, K)
    boot = get(case, "bootstrap", where, "num")
    term = get(case, "terminated", where, "bool")
    cpp = get(case, "cpp", where)
    cw = where + ".cpp"
    c = {k: np.array(num_list(cpp, k, cw, K)) for k in GAE_VECTORS}
    c.update({k: np.float64(get(cpp, k, cw, "num")) for k in GAE_SCALARS})
    return (float(gamma), float(lam), r, h, v, float(boot), term), c


def parse_two_hot(case, where):
    v_min, v_max = get(case, "v_min", where, "num"), get(case, "v_max", where, "num")
    B = get(case, "atoms", where)
    if type(B) is not int or B < 2:
        raise Malformed(f"{where}: key 'atoms' must be an int >= 2, got {B!r}")
    if not v_min < v_max:
        raise Malformed(f"{where}: need v_min < v_max, got {v_min}, {v_max}")
    y = num_list(case, "targets", where)
    cpp = get(case, "cpp", where)
    if not isinstance(cpp, list) or len(cpp) != len(y):
        raise Malformed(f"{where}: key 'cpp' must be a list of {len(y)} rows (one per target)")
    rows = [num_list({"cpp": row}, "cpp", f"{where}.cpp[{i}]", B) for i, row in enumerate(cpp)]
    return (float(v_min), float(v_max), B, y), np.array(rows).reshape(len(y), B)


# ----------------------------------------------------------------------------------- comparison

def run_checks(doc, tol):
    """Returns list of (name, passed, max_abs_diff). Raises Malformed on bad input."""
    if not isinstance(doc, dict) or ("gae" not in doc and "two_hot" not in doc):
        raise Malformed("top level: need an object with 'gae' and/or 'two_hot' lists")
    results = []

    def check(name, c, r):
        c, r = np.asarray(c, float), np.asarray(r, float)
        diff = np.abs(c - r)
        ok = bool(np.all(diff <= tol * np.maximum(1.0, np.abs(r))))  # NaN -> FAIL
        results.append((name, ok, float(np.max(diff)) if diff.size else 0.0))

    for key in ("gae", "two_hot"):
        if not isinstance(doc.get(key, []), list):
            raise Malformed(f"top level: '{key}' must be a list")
    parsed_gae = [parse_gae(c, f"gae[{i}]") for i, c in enumerate(doc.get("gae", []))]
    parsed_th = [parse_two_hot(c, f"two_hot[{i}]") for i, c in enumerate(doc.get("two_hot", []))]
    if not parsed_gae and not parsed_th:
        raise Malformed("top level: no cases")

    for i, (args, cpp) in enumerate(parsed_gae):
        ref = ref_gae(*args)
        for k in GAE_VECTORS + GAE_SCALARS:
            check(f"gae[{i}] {k}", cpp[k], ref[k])
        check(f"gae[{i}] prop1_ref(chunk_sum==step_sum)",
              ref["discounted_chunk_sum"], ref["discounted_step_sum"])

    for i, ((v_min, v_max, B, ys), cpp) in enumerate(parsed_th):
        ref = np.array([ref_two_hot(v_min, v_max, B, y) for y in ys]).reshape(len(ys), B)
        atoms = np.linspace(v_min, v_max, B)
        clamped = np.clip(ys, v_min, v_max)
        check(f"two_hot[{i}] projection", cpp, ref)
        for tag, p in (("ref", ref), ("cpp", cpp)):
            check(f"two_hot[{i}] {tag}_row_sum==1", p.sum(axis=1), np.ones(len(ys)))
            check(f"two_hot[{i}] {tag}_expectation==clamped_target", p @ atoms, clamped)
    return results


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--cases", help="case file written by the C++ side")
    g.add_argument("--make-selftest", metavar="FILE", help="write a selftest case file, then check it")
    ap.add_argument("--seed", type=int, default=0, help="selftest RNG seed")
    ap.add_argument("--tol", type=float, default=1e-9, help="relative tolerance (floor 1 on |ref|)")
    a = ap.parse_args()

    path = a.cases
    if a.make_selftest:
        make_selftest(a.make_selftest, a.seed)
        print(f"wrote {a.make_selftest}")
        path = a.make_selftest
    try:
        with open(path) as f:
            doc = json.load(f)
        results = run_checks(doc, a.tol)
    except (OSError, ValueError) as e:
        print(f"MALFORMED: cannot read {path}: {e}", file=sys.stderr)
        return 2
    except Malformed as e:
        print(f"MALFORMED: {e}", file=sys.stderr)
        return 2
    for name, ok, d in results:
        print(f"{'PASS' if ok else 'FAIL'}  {name:<52} max_abs_diff={d:.3e}")
    n_pass = sum(ok for _, ok, _ in results)
    print(f"{n_pass}/{len(results)} PASS")
    return 0 if n_pass == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
