"""``disasm``: plan disassembly in-process, or run the service.

Subcommands: ``analyze``, ``sequence``, ``motion``, ``plan``, ``compare``, ``generate``,
``samples``, ``serve``, ``api``, ``worker``, ``tenants``, ``keys``, ``openapi``. ``PATH`` is a
CAD file (STEP, GLB/glTF, OBJ), a ZIP or a folder of per-part meshes (sub-folders included;
``--flat`` reads only the top level), or ``sample:NAME`` for a bundled generated product (``disasm samples``
lists them). Options that are not flags can be given as a
JSON file (``--options FILE``, the same document as the REST API's job options).
Exit codes: 0 success, 1 planning failed at some level, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import time
from pathlib import Path
from typing import Any

from planning_core.errors import DisasmError, InputError

log = logging.getLogger("disasm")


# --------------------------------------------------------------------------- inputs
def _load_assembly(path: str, manifest: str | None, flat: bool = False) -> Any:
    if path.startswith("sample:"):
        from planning_core.samples import SAMPLES

        name = path.split(":", 1)[1]
        if name not in SAMPLES:
            raise InputError(
                f"unknown sample {name!r}; available: {', '.join(sorted(SAMPLES))}",
                code="unknown-sample",
                field="PATH",
            )
        return SAMPLES[name]()
    from planning_core.assembly import load_assembly

    return load_assembly(Path(path), manifest=Path(manifest) if manifest else None, recursive=not flat)


def _load_cell(cell: str | None, robot_flip: bool = False) -> Any:
    """A built-in cell by name (``default``, ``paper``, ...), a cell file, or the default cell.
    The no-stage flag is an option (``PlanOptions.rotary_stage``), applied by the pipeline."""
    from planning_core.cell import default_cell, load_cell
    from planning_core.cell.defaults import BUILTIN_CELLS, builtin_cell

    if cell in BUILTIN_CELLS:
        config = builtin_cell(cell)
    else:
        config = load_cell(Path(cell)) if cell else default_cell()
    if robot_flip and not config.refixture.robot:
        from planning_core.cell.config import CellConfig

        # re-validated: a cell whose arms cannot flip (one arm, no gripper) is refused by name
        config = CellConfig.model_validate(
            {**config.model_dump(), "refixture": {**config.refixture.model_dump(), "robot": True}}
        )
    return config


def _options(args: argparse.Namespace) -> Any:
    from planning_core.options import PlanOptions

    raw: dict[str, Any] = {}
    if getattr(args, "options", None):
        try:
            raw = json.loads(Path(args.options).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError(
                f"cannot read options file: {exc}", code="invalid-options", file=args.options
            ) from exc
    try:
        opts = PlanOptions.model_validate(raw)
    except Exception as exc:  # pydantic.ValidationError
        raise InputError(f"invalid options: {exc}", code="invalid-options", file=args.options) from exc
    if getattr(args, "seed", None) is not None:
        opts.seed = args.seed
    if getattr(args, "init", None):
        opts.sequence.init = args.init
    if getattr(args, "generations", None) is not None:
        opts.sequence.generations = args.generations
    if getattr(args, "population", None) is not None:
        opts.sequence.population = args.population
    if getattr(args, "target", None):
        opts.targets = list(args.target)
    if getattr(args, "targets_only", False):
        opts.sequence.targets_only = True
    if getattr(args, "no_rotary_stage", False):
        opts.rotary_stage = False
    if getattr(args, "no_refixture", False):
        opts.fixture.refixture = False
    if getattr(args, "feedback_rounds", None) is not None:
        opts.feedback.rounds = args.feedback_rounds
    if getattr(args, "no_supported_removal", False):
        opts.sequence.supported_removal = False
    if getattr(args, "no_unit_removal", False):
        opts.structure.unit_removal = False
    return opts


DEFAULT_PROCESSES_CAP = 2
"""The CLI's default worker processes: the cores, at most this (the parallel parts of a plan
are a minority of its time; more processes add memory, not speed, on a laptop)."""


def _processes(args: argparse.Namespace) -> int:
    n = getattr(args, "processes", None)
    if n is None:
        return min(DEFAULT_PROCESSES_CAP, os.cpu_count() or 1)
    if n < 1:
        raise InputError(
            f"--processes must be at least 1, got {n}", code="invalid-options", field="processes"
        )
    return int(n)


def _emit(doc: Any, as_json: bool, text: str) -> None:
    if as_json:
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(text.rstrip() + "\n")


class _ProgressBar:
    """A one-line progress bar on stderr (only when it is a terminal, else level lines)."""

    def __init__(self) -> None:
        self._tty = sys.stderr.isatty()
        self._level = ""
        self._t0 = time.perf_counter()

    def __call__(self, event: Any) -> None:
        if self._tty:
            filled = int(event.percent / 2.5)
            sys.stderr.write(
                f"\r[{'#' * filled}{'.' * (40 - filled)}] {event.percent:5.1f}% {event.level:<9}"
                f" {time.perf_counter() - self._t0:6.1f}s"
            )
            if event.percent >= 100:
                sys.stderr.write("\n")
            sys.stderr.flush()
        elif event.level != self._level or event.level_percent >= 100:
            self._level = event.level
            sys.stderr.write(
                f"{time.perf_counter() - self._t0:7.1f}s {event.percent:5.1f}% {event.message}\n"
            )


# --------------------------------------------------------------------------- commands
def cmd_analyze(args: argparse.Namespace) -> int:
    from planning_core.structure import analyze
    from planning_core.structure.summary import summary_text

    assembly = _load_assembly(args.path, args.manifest, args.flat)
    analysis = analyze(assembly, processes=_processes(args))
    _emit(analysis.to_json(), args.json, summary_text(analysis))
    return 0


def _run_levels(args: argparse.Namespace, upto: str) -> Any:
    """Run the pipeline up to (and including) level ``upto`` and return the Plan."""
    from planning_core.pipeline import plan

    assembly = _load_assembly(args.path, args.manifest, args.flat)
    cell = _load_cell(getattr(args, "cell", None), getattr(args, "robot_flip", False))
    return plan(
        assembly, cell, _options(args), progress=_ProgressBar(), stop_after=upto, processes=_processes(args)
    )


def _level_command(args: argparse.Namespace, level: str, keys: tuple[str, ...]) -> int:
    """Run up to ``level`` and print its text summary, or the listed plan-document keys as JSON."""
    from planning_core import document

    result = _run_levels(args, level)
    text = document.sequence_text(result) if level == "sequence" else document.motion_text(result)
    doc = result.to_json()
    _emit({k: doc[k] for k in keys}, args.json, text)
    return 0 if result.status == "succeeded" else 1


def cmd_sequence(args: argparse.Namespace) -> int:
    return _level_command(
        args, "sequence", ("status", "failure", "sequence", "pareto_front", "history", "left_in_place")
    )


def cmd_motion(args: argparse.Namespace) -> int:
    return _level_command(
        args, "motion", ("status", "failure", "sequence", "allocation", "motions", "tool_changes")
    )


def cmd_plan(args: argparse.Namespace) -> int:
    from planning_core.document import plan_text, write_outputs

    result = _run_levels(args, "schedule")
    out = Path(args.out)
    files = write_outputs(result, out)
    sys.stdout.write(plan_text(result) + "\n")
    sys.stdout.write("wrote " + ", ".join(str(f) for f in files) + "\n")
    return 0 if result.status == "succeeded" else 1


def cmd_compare(args: argparse.Namespace) -> int:
    from planning_core.compare import compare_plans, comparison_text
    from planning_core.pipeline import plan

    assembly = _load_assembly(args.path, args.manifest, args.flat)
    cell = _load_cell(args.cell, getattr(args, "robot_flip", False))
    results = {}
    for label, stage in (("without rotary stage", False), ("with rotary stage", True)):
        opts = _options(args)
        opts.rotary_stage = stage  # the pipeline fixes the stage of the cell for "without"
        sys.stderr.write(f"planning {label}\n")
        results[stage] = plan(assembly, cell, opts, progress=_ProgressBar(), processes=_processes(args))
    comparison = compare_plans(results[True], results[False])
    if args.json:
        sys.stdout.write(json.dumps(comparison.to_json(), indent=2) + "\n")
    else:
        sys.stdout.write(comparison_text(comparison) + "\n")
    return 0 if all(r.status == "succeeded" for r in results.values()) else 1


def cmd_generate(args: argparse.Namespace) -> int:
    from planning_core.samples import SAMPLES, export_assembly, generate_product

    if args.name:
        if args.name not in SAMPLES:
            raise InputError(f"unknown sample {args.name!r}", code="unknown-sample", field="name")
        assembly = SAMPLES[args.name]()
    else:
        assembly = generate_product(args.parts, seed=args.seed)
    out = export_assembly(assembly, Path(args.out))
    sys.stdout.write(f"wrote {len(assembly.parts)} parts to {out}\n")
    return 0


def cmd_samples(args: argparse.Namespace) -> int:
    from planning_core.samples import SAMPLES

    for name in sorted(SAMPLES):
        sys.stdout.write(f"sample:{name}\n")
    return 0


def cmd_serve(args: argparse.Namespace) -> int:
    from app.serve import run_server

    run_server(args.host, args.port, with_worker=not args.no_worker)
    return 0


def cmd_api(args: argparse.Namespace) -> int:
    from app.api_server import exec_api_server

    exec_api_server(args.host, args.port)  # does not return: the process becomes the server
    return 0


def cmd_worker(args: argparse.Namespace) -> int:
    from worker.main import run_worker

    run_worker(concurrency=args.concurrency)
    return 0


def cmd_openapi(args: argparse.Namespace) -> int:
    from app.openapi_export import export

    export(Path(args.out))
    return 0


def _db_sessions() -> Any:
    """Sessions on the configured database (``DISASM_DATABASE_URL``), migrated to the head."""
    from app.db.migrate import upgrade
    from app.db.session import make_engine, make_sessionmaker
    from app.settings import Settings

    settings = Settings()
    settings.ensure_dirs()
    url = settings.resolved_database_url
    upgrade(url)
    return make_sessionmaker(make_engine(url))


def _when(t: Any) -> str:
    return "-" if t is None else f"{t:%Y-%m-%d %H:%M:%S}"


def cmd_tenants(args: argparse.Namespace) -> int:
    from app import keys

    sessions = _db_sessions()
    if args.action == "create":
        tenant_id, key_id, key = keys.create_tenant(sessions, args.name, keys.cli_actor())
        sys.stdout.write(f"tenant {args.name} ({tenant_id}), key {key_id}:\n{key}\n")
        sys.stderr.write("the key is shown once: store it now (the server keeps its SHA-256 only)\n")
    else:
        sys.stdout.write(f"{'id':<28}{'name':<32}active keys\n")
        for tenant_id, name, n in keys.list_tenants(sessions):
            sys.stdout.write(f"{tenant_id:<28}{name:<32}{n}\n")
    return 0


def _tenants_checked(args: argparse.Namespace) -> int:
    if args.action == "create" and not args.name:
        raise InputError("tenants create needs a NAME", code="missing-name", field="NAME")
    return cmd_tenants(args)


def cmd_keys(args: argparse.Namespace) -> int:
    from app import keys

    sessions = _db_sessions()
    if args.action == "create":
        if not args.tenant:
            raise InputError("keys create needs --tenant NAME", code="missing-tenant", field="--tenant")
        key_id, key = keys.create_key(sessions, args.tenant, keys.cli_actor())
        sys.stdout.write(f"key {key_id} for tenant {args.tenant}:\n{key}\n")
        sys.stderr.write("the key is shown once: store it now (the server keeps its SHA-256 only)\n")
    elif args.action == "revoke":
        if not args.key_id:
            raise InputError(
                "keys revoke needs a KEY_ID (see `disasm keys list`)", code="missing-key", field="KEY_ID"
            )
        info = keys.revoke_key(sessions, args.key_id, keys.cli_actor())
        sys.stdout.write(f"revoked key {info.id} ({info.prefix}...) of tenant {info.tenant}\n")
    else:
        sys.stdout.write(f"{'id':<28}{'tenant':<24}{'prefix':<14}{'created':<21}revoked\n")
        for k in keys.list_keys(sessions, args.tenant):
            sys.stdout.write(
                f"{k.id:<28}{k.tenant:<24}{k.prefix:<14}{_when(k.created_at):<21}{_when(k.revoked_at)}\n"
            )
    return 0


# --------------------------------------------------------------------------- parser
def _flat(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--flat", action="store_true", help="folder/ZIP: read only top-level part files (no sub-folders)"
    )


def _processes_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--processes",
        type=int,
        default=None,
        metavar="N",
        help="worker processes for independent questions (default: the CPU cores, at most 2); "
        "the result is the same for any N",
    )


def _common(p: argparse.ArgumentParser, cell: bool = True) -> None:
    p.add_argument("path", metavar="PATH", help="CAD file, ZIP, folder of part meshes, or sample:NAME")
    p.add_argument("--manifest", metavar="FILE", help="JSON manifest (units, up axis, base, targets, labels)")
    _flat(p)
    p.add_argument("--seed", type=int, help="random seed (default 0)")
    p.add_argument("--options", metavar="FILE", help="JSON planning options (as the REST API's)")
    p.add_argument("--target", action="append", metavar="NAME", help="part to recover (repeatable)")
    p.add_argument("--no-refixture", action="store_true", help="plan in the imported pose only (no flips)")
    p.add_argument(
        "--feedback-rounds", type=int, metavar="N", help="motion -> sequence feedback rounds (default 3)"
    )
    p.add_argument(
        "--no-supported-removal", action="store_true", help="strict stability: no part held by the other arm"
    )
    p.add_argument(
        "--no-unit-removal",
        action="store_true",
        help="interlocked groups stay (they are not removed as one body)",
    )
    _processes_option(p)
    if cell:
        p.add_argument(
            "--cell",
            metavar="NAME|FILE",
            help="built-in cell (default, default-no-stage, paper, paper-no-stage) or a cell JSON/YAML file",
        )
        p.add_argument("--no-rotary-stage", action="store_true", help="plan without the rotary stage")
        p.add_argument(
            "--robot-flip",
            action="store_true",
            help="the two arms may turn the product over (cell.refixture.robot); the operator otherwise",
        )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="disasm", description=__doc__.split("\n\n")[0])
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("analyze", help="structural analysis: contacts, blocking, fasteners, CCC graph")
    p.add_argument("path", metavar="PATH")
    p.add_argument("--manifest", metavar="FILE")
    _flat(p)
    p.add_argument("--json", action="store_true", help="full JSON instead of the summary")
    _processes_option(p)
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("sequence", help="structure -> sequence (NSGA-III)")
    _common(p)
    p.add_argument("--init", choices=["ccc", "cc", "random"])
    p.add_argument("--generations", type=int)
    p.add_argument("--population", type=int)
    p.add_argument("--targets-only", action="store_true", help="stop once every target is out")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_sequence)

    p = sub.add_parser("motion", help="structure -> sequence -> task -> motion")
    _common(p)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_motion)

    p = sub.add_parser("plan", help="the whole hierarchy; writes plan.json, schedule.json, gantt.svg/png")
    _common(p)
    p.add_argument("--out", default="out", metavar="DIR")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("compare", help="plan with and without the rotary stage, side by side")
    _common(p)
    p.add_argument(
        "--json",
        action="store_true",
        help="print with_stage / without_stage / like_for_like figures and the cuts as JSON",
    )
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("generate", help="write a generated sample product (STL per part + manifest)")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--name", help="a bundled sample (see `disasm samples`)")
    g.add_argument("--parts", type=int, help="generate an enclosure product of about N parts")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, metavar="DIR")
    p.set_defaults(func=cmd_generate)

    p = sub.add_parser("samples", help="list bundled sample products")
    p.set_defaults(func=cmd_samples)

    p = sub.add_parser("serve", help="run the REST API (and a local worker) on this machine")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--no-worker", action="store_true", help="API only; run `disasm worker` separately")
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser(
        "api",
        help="run the API server alone (granian; the deployment's api service; migrate first)",
    )
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.set_defaults(func=cmd_api)

    p = sub.add_parser("worker", help="run a planning worker against the configured broker")
    p.add_argument("--concurrency", type=int, default=None)
    p.set_defaults(func=cmd_worker)

    p = sub.add_parser("tenants", help="tenants of the configured database (DISASM_DATABASE_URL)")
    p.add_argument("action", choices=["create", "list"])
    p.add_argument("name", nargs="?", default=None, help="tenant name (create)")
    p.set_defaults(func=_tenants_checked)

    p = sub.add_parser("keys", help="API keys: create (shown once), list, revoke (takes effect at once)")
    p.add_argument("action", choices=["create", "list", "revoke"])
    p.add_argument("key_id", nargs="?", default=None, metavar="KEY_ID", help="key to revoke")
    p.add_argument("--tenant", help="tenant name or id (create; list: only its keys)")
    p.set_defaults(func=cmd_keys)

    p = sub.add_parser("openapi", help="export the OpenAPI document")
    p.add_argument("--out", default="openapi/openapi.json")
    p.set_defaults(func=cmd_openapi)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    try:
        return int(args.func(args))
    except InputError as exc:
        sys.stderr.write(f"disasm: error: {exc}\n")
        return 2
    except DisasmError as exc:
        sys.stderr.write(f"disasm: {exc}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write("disasm: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
