"""``python -m obe run-info|publish|publish-part|drop-stale|restore|restore-tree|sums|check``:
provenance, the published data and the committed checksums."""
from __future__ import annotations

import os
import sys
from pathlib import Path


def cmd_run_info(args) -> None:
    from obe import results
    from obe.results.published import run_info

    results.atomic_write_text(args.out, results.canonical_json(run_info(args.source)) + "\n")


def cmd_publish(args) -> None:
    from obe.results import published

    written, machines = published.publish_recorded(args.runs, args.results, args.data,
                                                   from_parts=True)
    total = sum(p.stat().st_size for p in written)
    recorded = sum(m is not None for m in machines.values())
    print(f"published {len(written)} tables under {args.data}: {total / 1e6:.2f} MB "
          f"({published.MACHINES_FILE}: {recorded} of {len(machines)} with their machine)",
          file=sys.stderr)


def _part_config(args) -> dict:
    """The merged ``--config`` files, on ``--results`` where given (publish-part, drop-stale)."""
    from obe.workflow.config import load_config

    config = load_config(*args.config)
    return dict(config, output_root=args.results) if args.results else config


def cmd_publish_part(args) -> None:
    from obe.workflow import parts
    from obe.results import published
    from obe import results

    config = _part_config(args)
    root = config["output_root"]
    if os.path.realpath(args.data) == os.path.realpath(config["data_dir"]):
        raise SystemExit(f"error: --data {args.data} is the published data of the committed "
                         "figures; a part goes under data/partial/<name> (a complete run is "
                         "published by `snakemake --cores 2 publish`)")
    part = parts.deep_part(config)
    keep = [published.packed_path(p, root, args.data) for p in part.done]
    stale = parts.stale_files(args.data, keep)
    if stale and not args.prune:
        raise SystemExit(f"error: {args.data} holds {len(stale)} file(s) that are not done "
                         f"outputs of this config under {root}, e.g. {stale[0]}: restore "
                         f"the part first (`python -m obe restore-tree --data {args.data} "
                         f"--results {root}`) if they come from an earlier part, or rerun "
                         "with --prune to delete them (git keeps the old ones)")
    written, machines = published.publish_recorded(part.done, root, args.data, from_parts=False)
    for p in stale:
        p.unlink()
    by_done = {Path(p): machines[k.relative_to(args.data).as_posix()]
               for p, k in zip(part.done, keep)}
    status = parts.status_markdown(part, root, " + ".join(args.config), by_done)
    results.atomic_write_text(os.path.join(args.data, "STATUS.md"), status)
    total = sum(p.stat().st_size for p in written)
    print(f"published {len(written)} files under {args.data} ({total / 1e6:.2f} MB), "
          f"pruned {len(stale)}; {len(part.missing)} deep jobs missing"
          + "".join(f"\n  {m}" for m in part.missing), file=sys.stderr)


def cmd_drop_stale(args) -> None:
    from obe.workflow import parts

    config = _part_config(args)
    stale = parts.deep_part(config).stale
    for p in stale:
        if not args.dry_run:
            p.unlink()
        print(f"{'would remove' if args.dry_run else 'removed'} {p}", file=sys.stderr)
    print(f"{len(stale)} file(s) under {config['output_root']} held another run than "
          f"{' + '.join(args.config)} expects at their path"
          + (" (dry run: nothing removed)" if args.dry_run else
             "; Snakemake trains those jobs again"), file=sys.stderr)


def cmd_restore(args) -> None:
    from obe.results import published

    published.restore(args.packed, args.out)


def cmd_restore_tree(args) -> None:
    from obe.results import published

    replaced: list = []
    restored, kept = published.restore_tree(args.data, args.results, replace=args.replace,
                                            replaced=replaced)
    for out in replaced:
        print(f"replaced {out} (other bytes) with the published table", file=sys.stderr)
    print(f"restored {len(restored)} tables from {args.data} under {args.results} "
          f"({len(replaced)} of them replacing other bytes; {len(kept)} already there, "
          "identical)", file=sys.stderr)


def cmd_sums(args) -> None:
    from obe.results import published

    published.write_sums(args.files, args.out)


def cmd_check(args) -> None:
    from obe.results import published
    from obe import results

    same, diff, new = published.check_against(args.files, args.sums)
    text = published.check_markdown(same, diff, new, args.sums)
    results.atomic_write_text(args.out, text)
    print(text, end="", file=sys.stderr)


def add_subcommands(sub) -> None:
    """Register ``run-info``, ``publish``, ``publish-part``, ``drop-stale``, ``restore``,
    ``restore-tree``, ``sums`` and ``check`` on the ``python -m obe`` parser ``sub``."""
    ri = sub.add_parser("run-info", help="provenance of a results tree (Python, packages, CPU)")
    ri.add_argument("--source", choices=["train", "published"], required=True)
    ri.add_argument("--out", required=True)
    ri.set_defaults(func=cmd_run_info)

    pu = sub.add_parser("publish", help="pack run tables into the committed data/ tree")
    pu.add_argument("--results", required=True, help="the output root the runs live under")
    pu.add_argument("--data", required=True, help="the published data root (data/)")
    pu.add_argument("--runs", nargs="+", required=True)
    pu.set_defaults(func=cmd_publish)

    pp = sub.add_parser("publish-part", help="pack the deep outputs done so far of a run made "
                        "by parts (config/config.yaml and its overlays) under data/partial/<name>")
    pp.add_argument("--config", nargs="+", required=True,
                    help="config/config.yaml, then its overlays (as Snakemake's --configfile)")
    pp.add_argument("--data", required=True, help="e.g. data/partial/<name>")
    pp.add_argument("--results", help="results root (default: the config's output_root)")
    pp.add_argument("--prune", action="store_true",
                    help="delete files under --data that are not done outputs of this config")
    pp.set_defaults(func=cmd_publish_part)

    ds = sub.add_parser("drop-stale", help="remove the deep tables under the results root that "
                                           "hold another run than this config expects at their "
                                           "path (and their benchmark files), so Snakemake "
                                           "trains those jobs again")
    ds.add_argument("--config", nargs="+", required=True,
                    help="config files, merged in order (e.g. config/config.yaml <overlay.yaml>)")
    ds.add_argument("--results", help="results root (default: the config's output_root)")
    ds.add_argument("--dry-run", action="store_true", help="only name them")
    ds.set_defaults(func=cmd_drop_stale)

    ro = sub.add_parser("restore", help="unpack one published table to its run-table path")
    ro.add_argument("--packed", required=True)
    ro.add_argument("--out", required=True)
    ro.set_defaults(func=cmd_restore)

    rt = sub.add_parser("restore-tree", help="unpack every table published under a data "
                                             "directory into the results tree (resume a run "
                                             "made by parts)")
    rt.add_argument("--data", required=True, help="e.g. data/partial/<name>")
    rt.add_argument("--results", required=True, help="the output root (results)")
    rt.add_argument("--replace", action="store_true",
                    help="overwrite a table under --results that differs from the published "
                         "one (a part of an overlay restored over data/'s tree), naming each")
    rt.set_defaults(func=cmd_restore_tree)

    su = sub.add_parser("sums", help="write a sha256sum-format checksum file")
    su.add_argument("--out", required=True)
    su.add_argument("files", nargs="+")
    su.set_defaults(func=cmd_sums)

    ck = sub.add_parser("check", help="regenerated files vs the committed checksums")
    ck.add_argument("--sums", required=True)
    ck.add_argument("--out", required=True, help="output: the verdict (.md)")
    ck.add_argument("files", nargs="+")
    ck.set_defaults(func=cmd_check)
