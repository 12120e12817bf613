"""Markdown tables of ``results/positive_inertia.json`` (bench_positive_inertia.py)."""

import json
from pathlib import Path

R = json.loads(
    (Path(__file__).parent / "results" / "positive_inertia.json").read_text()
)


def pct(x):
    return f"{100 * x:.1f} %"


print(
    "| robot, samples | model | not PD +-45 / +-90 / full | rel. error of M +-45 / +-90 / full | nMSE interp. / extrap. | fit |"
)
print("|---|---|---|---|---|---|")
for row in R.get("table", []):
    for mode in ("off", "enforce"):
        r = row[mode]
        label = "unconstrained" if mode == "off" else "enforced"
        print(
            f"| {row['robot']}, {row['n_train']} | {label} | "
            + " / ".join(pct(r[f"not_pd_{k}"]) for k in ("45", "90", "full"))
            + " | "
            + " / ".join(pct(r[f"rel_err_M_{k}"]) for k in ("45", "90", "full"))
            + f" | {r['nmse_interpolation']:.2e} / {r['nmse_extrapolation']:.2e} | {r['fit_s']} s |"
        )
print()
print(
    "| robot, samples | status | cuts | min eig. 1e5 random / minimiser (kg m^2) | proof | boxes | proof time | fit ratio | nMSE ratio interp. / extrap. |"
)
print("|---|---|---|---|---|---|---|---|---|")
for row in R.get("table", []):
    e, o = row["enforce"], row["off"]
    print(
        f"| {row['robot']}, {row['n_train']} | {e['status']} | {e['n_cuts']} | "
        f"{e['min_eig_1e5']:.2e} / {e['min_eig_minimiser']:.2e} | {e['proof']} | {e['proof_boxes']} | "
        f"{e['proof_s']} s | {row['fit_ratio']} | "
        f"{e['nmse_interpolation'] / o['nmse_interpolation']:.2f} / {e['nmse_extrapolation'] / o['nmse_extrapolation']:.2f} |"
    )
if "auto" in R:
    print()
    print(
        "| robot, samples | auto: kept | squared posterior distance / limit | nMSE interp. / extrap. | fit |"
    )
    print("|---|---|---|---|---|")
    for r in R["auto"]:
        d = r["posterior_distance"]
        if r["projected"]:
            kept = "the projection"
        elif d is None:
            kept = "the fit (positive definite as fitted)"
        else:
            kept = "the fit (projection outside the credible region)"
        dist = "-" if d is None else f"{d:.1f} / {r['credible_limit']:.1f}"
        print(
            f"| {r['robot']}, {r['n_train']} | {kept} | {dist} | "
            f"{r['nmse_interpolation']:.2e} / {r['nmse_extrapolation']:.2e} | {r['fit_s']} s |"
        )
if "rollout" in R:
    print()
    print(json.dumps(R["rollout"]))
