"""Regenerate our analogues of the paper's Fig. 2, 3 and 4 and a table of Table 1's gaits.

Writes into a folder (default docs/figures):
  fig2-height.png     the height functions F1..F3 (Fig. 2 a-c), Table 1's closed-form gaits on top
  fig2-gamma.png      the gamma functions G1..G3 (Fig. 2 d-f)
  fig3-delta-rho.png  Delta_rho < 0 and the rho_dot = 0 fields (Fig. 3), with the optimized
                      purely kinematic gaits that replace the paper's polygons
  fig4-motions.png    the nine Table 1 cells (Fig. 4 a-i): rows kinematic / dynamic /
                      kino-dynamic, columns x / y / theta
  table1.md, table1.csv  each gait's displacement, phases, max |rho| and measured family

The six dynamic and kino-dynamic gaits are the paper's closed forms exactly as printed; the
three purely kinematic ones are solved (named problems vis-kinematic-x/-y/-theta), because
the paper's polygons pass through the singular configurations and its shrunk versions are
not given in closed form.

Usage: python scripts/reproduce_paper.py [-o DIR] [--cycles 3] [--grid 101]
"""

from __future__ import annotations

import argparse
import csv
import os
import time

import snakeplan as sp
from snakeplan import plot
from snakeplan.problems import load_problem

DIRECTIONS = ("x", "y", "theta")
FAMILIES = ("kinematic", "dynamic", "kinodynamic")


def gaits(cycles: int):
    """(family, direction, label, system, Motion) for the nine cells, row-major as Fig. 4 a-i."""
    board = sp.systems.variable_inertia_snakeboard()
    cells = []
    for i, d in enumerate(DIRECTIONS):
        sol = sp.solve(load_problem(f"vis-kinematic-{d}"))
        if not sol.success:
            raise SystemExit(f"vis-kinematic-{d} did not solve: {sol.return_status}")
        m = sp.evaluate(sol.system, sol.to_gait(), cycles=cycles)
        cells.append(("kinematic", d, f"vis-kinematic-{d} (optimized)", sol.system, m))
    for fam in ("dynamic", "kinodynamic"):
        for i, d in enumerate(DIRECTIONS):
            g = sp.gaits.table1(f"{fam}-{i + 1}")
            cells.append((fam, d, g.name, board, sp.evaluate(board, g, cycles=cycles)))
    return board, cells


def write_table(folder, cells, cycles):
    header = ["cell", "requested", "direction", "gait", "x", "y", "theta", "I_geo1", "I_geo2", "I_geo3",
              "I_dyn1", "I_dyn2", "I_dyn3", "max_abs_rho", "family"]
    rows = []
    for k, (fam, d, label, _, m) in enumerate(cells):
        dd = m.displacement
        rows.append([f"({'abcdefghi'[k]})", fam, d, label, dd.x, dd.y, dd.theta, *m.I_geo, *m.I_dyn,
                     m.rho_max_abs, m.family])
    with open(os.path.join(folder, "table1.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows([[f"{v:.6g}" if isinstance(v, float) else v for v in r] for r in rows])
    lines = [f"Net motion over {cycles} cycles (m, m, rad; phases in body coordinates), reduced model.", "",
             "| cell | requested | gait | x | y | theta | I_GEO (body) | I_DYN (body) | max abs rho | measured |",
             "| --- | --- | --- | ---: | ---: | ---: | --- | --- | ---: | --- |"]
    for r in rows:
        geo = ", ".join(f"{v:+.3f}" for v in r[7:10])
        dyn = ", ".join(f"{v:+.3f}" for v in r[10:13])
        lines.append(f"| {r[0]} | {r[1]} {r[2]} | {r[3]} | {r[4]:+.4f} | {r[5]:+.4f} | {r[6]:+.4f} | {geo} | {dyn} "
                     f"| {r[13]:.2g} | {r[14]} |")
    with open(os.path.join(folder, "table1.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default=os.path.join("docs", "figures"), help="folder (created if missing)")
    ap.add_argument("--cycles", type=int, default=3, help="gait cycles in Fig. 4 and the table (default 3)")
    ap.add_argument("--grid", type=int, default=101, help="points per base axis for Fig. 2 and 3")
    ap.add_argument("--dpi", type=int, default=80)
    args = ap.parse_args(argv)
    os.makedirs(args.output, exist_ok=True)
    t0 = time.perf_counter()
    board, cells = gaits(args.cycles)
    one = [(label, m.r[: (m.t.size - 1) // m.cycles + 1]) for fam, _, label, _, m in cells]
    closed_form = [c for c, cell in zip(one, cells) if cell[0] != "kinematic"]
    kinematic = [c for c, cell in zip(one, cells) if cell[0] == "kinematic"]

    def out(name):
        return os.path.join(args.output, name)

    plot.save_figure(plot.height(board, grid=args.grid, curves=closed_form[3:]), out("fig2-height.png"), dpi=args.dpi)
    plot.save_figure(plot.gamma(board, grid=args.grid, curves=closed_form[:3]), out("fig2-gamma.png"), dpi=args.dpi)
    plot.save_figure(plot.delta_rho(board, grid=args.grid, curves=kinematic), out("fig3-delta-rho.png"), dpi=args.dpi)
    labels = [f"({'abcdefghi'[k]}) {label}" for k, (_, _, label, _, _) in enumerate(cells)]
    fig = plot.motion([c[3] for c in cells], [c[4] for c in cells], labels=labels, ncols=3)
    plot.save_figure(fig, out("fig4-motions.png"), dpi=args.dpi)
    for line in write_table(args.output, cells, args.cycles):
        print(line)
    print(f"wrote {args.output}/fig2-height.png, fig2-gamma.png, fig3-delta-rho.png, fig4-motions.png, "
          f"table1.md, table1.csv in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
