"""Migration of the committed deep runs (2026-12-15): name the network in their specs.

The deep runs in ``data/`` were trained before the Taxi network became a grid dimension
(``deep.grid.network``, issue 13), when Taxi had only the conv heads and Acrobot only its MLPs.
Their results do not change; their specs now say so, as the code writes them today:

* the run table's ``config`` field gains ``"network"`` (top level, beside the other env
  settings) and ``spec.hyper.network``: ``conv`` on Taxi, ``mlp`` on Acrobot;
* grid runs and their benchmark files take the new names ``<algo>_<network>_h<H>_<boot>``.

Only the one spec line of each packed table changes (the packed format stores it once); the
rows are byte for byte the same. ``tests/results/test_published_data.py`` retrains committed deep seeds
from the migrated specs and requires the same rows. Run once from the repository root:
``python data/migrations/add_network.py`` (a second run finds nothing to do).
"""
from __future__ import annotations

import json
import lzma
import re
from pathlib import Path

from obe.results.published import HEADER, unpack
from obe.results import canonical_json

DATA = Path(__file__).resolve().parents[1]
NETWORK = {"taxi": "conv", "acrobot": "mlp"}
GRID_NAME = re.compile(r"^(?P<algo>[a-z]+)_h(?P<hidden>\d+)_(?P<boot>boot|noboot)$")


def _migrate_field(field: str) -> str:
    """``,"<csv-quoted canonical JSON>"`` -> the same with the network named."""
    assert field.startswith(',"') and field.endswith('"'), field[:40]
    cfg = json.loads(field[2:-1].replace('""', '"'))
    net = NETWORK[cfg["env"]]
    if cfg.get("network") == net:
        return field
    cfg["network"] = net
    cfg["spec"]["hyper"]["network"] = net
    return ',"' + canonical_json(cfg).replace('"', '""') + '"'


def migrate_table(path: Path) -> bool:
    packed = path.read_bytes()
    body = lzma.decompress(packed).decode()
    first, sep, rest = body.partition("\n")
    assert first.startswith(HEADER), f"{path}: not a packed table with a constant config"
    new_first = HEADER + _migrate_field(first[len(HEADER):])
    if new_first == first:
        return False
    out = lzma.compress((new_first + sep + rest).encode(), preset=9 | lzma.PRESET_EXTREME)
    unpack(out, str(path))  # must still unpack
    path.write_bytes(out)
    return True


def grid_name(stem: str, env: str) -> str | None:
    m = GRID_NAME.match(stem)
    return None if m is None else f"{m['algo']}_{NETWORK[env]}_h{m['hidden']}_{m['boot']}"


def main() -> None:
    changed = 0
    for path in sorted((DATA / "runs" / "deep").rglob("*.csv.xz")):
        changed += migrate_table(path)
    for path in sorted((DATA / "grid").rglob("*.csv.xz")):
        env = path.parent.name
        changed += migrate_table(path)
        new = grid_name(path.name[: -len(".csv.xz")], env)
        if new is not None:
            path.rename(path.with_name(new + ".csv.xz"))
            changed += 1
    for path in sorted((DATA / "benchmarks" / "train_deep_grid").glob("*.tsv")):
        env, _, stem = path.stem.partition("_")
        new = grid_name(stem, env)
        if new is not None:
            path.rename(path.with_name(f"{env}_{new}.tsv"))
            changed += 1
    print(f"add_network: {changed} changes under {DATA}")


if __name__ == "__main__":
    main()
