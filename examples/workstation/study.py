"""A workstation study: how much of the population reaches a shelf above a bench, for eight
shelf heights and two depths, with their strength and balance kept.

    scripts/python.sh install
    .venv/bin/python examples/workstation/study.py [--scheduler tcp://host:8786] [--bodies N]

Writes workstation-study.parquet, workstation-study.csv and workstation-accommodation.png
into the working folder.
"""

import argparse
import json
from pathlib import Path

from mannequin.study import Study, accommodation, plot_accommodation, run, write_table

here = Path(__file__).resolve().parent
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--scheduler", default=None, help="a Dask scheduler's address (default: this machine)")
parser.add_argument("--bodies", type=int, default=None, help="population size (default: the spec's)")
parser.add_argument("--out", type=Path, default=Path("."), help="output folder")
args = parser.parse_args()

spec = json.loads((here / "study.json").read_text())
if args.bodies is not None:
    spec["population"]["bodies"] = args.bodies
study = Study(spec, base=here)
print(study)
table = run(study, scheduler=args.scheduler)
summary = accommodation(table, study)
args.out.mkdir(parents=True, exist_ok=True)
write_table(table, parquet=args.out / "workstation-study.parquet", csv=args.out / "workstation-study.csv")
plot_accommodation(summary, study, args.out / "workstation-accommodation.png")
print(summary.to_string(index=False))
