#!/usr/bin/env python3
"""Combine `reenact eval behavior --json` outputs into the paper's tables, one row per model.

Usage: eval_table.py NAME=FILE.json [NAME=FILE.json ...]   (markdown on stdout)
"""
import json
import sys


def num(v, digits=2):
    return "n/a" if v is None else f"{v:.{digits}f}"


def main(args):
    runs = []
    for a in args:
        name, _, path = a.rpartition("=")
        with open(path) as f:
            runs.append((name, json.load(f)))
    if not runs:
        sys.exit(__doc__)
    hs = ["1", "10", "20", "30", "40", "50"]
    first = runs[0][1]
    print(f"Held-out split: {first['test_windows']} windows; training split: {first['train_windows']}. "
          "TDE and RE: L2 of the 51-d pose in z-scored units; ASD/FSD/APD: metres.\n")
    print("Table 1 (transfer to unrelated postures)\n")
    print("| model | " + " | ".join(f"RE@{h} / TDE@{h}" for h in hs) + " | acc | d_beta | KL (nats) |")
    print("|---|" + "---|" * (len(hs) + 3))
    for name, r in runs:
        cells = [f"{num(r['re'][h])} / {num(r['tde'][h])}" for h in hs]
        print(f"| {name} | " + " | ".join(cells) +
              f" | {num(r['accuracy'], 3)} | {num(r['d_beta']['mean'])} ± {num(r['d_beta']['std'])} | {num(r['kl_test'], 1)} |")
    print(f"\nAction classifier on real held-out windows (upper bound): "
          + ", ".join(f"{name} {num(r['accuracy_real'], 3)}" for name, r in runs) + "\n")
    print("Table 2 (diversity of samples, metres) and Table 4 (APD, N = 50)\n")
    print("| model | sampler | ASD N=10 | FSD N=10 | ASD N=50 | FSD N=50 | APD N=50 |")
    print("|---|---|---|---|---|---|---|")
    for name, r in runs:
        print(f"| {name} | {r['sampler']} | {num(r['asd']['10'], 3)} | {num(r['fsd']['10'], 3)} | "
              f"{num(r['asd']['50'], 3)} | {num(r['fsd']['50'], 3)} | {num(r['apd'], 3)} |")
    print("\nTable 3 (realism: mean 'real' probability of held-out generated sequences; 0.5 = indistinguishable)\n")
    print("| model | self-reconstruction | transfer | prior samples | flow samples | log p(z)/dim prior → flow |")
    print("|---|---|---|---|---|---|")
    for name, r in runs:
        rr = r["realism"]
        print(f"| {name} | {num(rr['self'], 3)} | {num(rr['transfer'], 3)} | {num(rr['prior'], 3)} | "
              f"{num(rr['flow'], 3)} | {num(r.get('prior_loglik_per_dim'))} → {num(r['flow_loglik_per_dim'])} |")


if __name__ == "__main__":
    main(sys.argv[1:])
