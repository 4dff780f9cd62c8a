"""The import report: the printed summary and ``import-report.md``: the model, its solver and workspace, every
block by its full Simulink path with its type and what became of it (translated to which quadflow block,
substituted by --map, virtual and resolved into wires, or refused and why), the names changed, then the counts
by type."""
from __future__ import annotations

from collections import Counter, defaultdict

OUTCOMES = ("translated", "substituted", "virtual", "refused")


def _cell(text) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def report_markdown(sl, path, tr, solver: dict, notes: list, skipped: list, workspace: dict, root_file: str,
                    texts: dict) -> str:
    counts = Counter(r.outcome for r in tr.records)
    lines = [f"# Import of {path.name}", "",
             f"- model: `{sl.name}` (Simulink {sl.version or 'version not given'}; {sl.fmt}, {sl.layout})",
             f"- diagram: `{root_file}`; subsystem files: "
             + (", ".join(f"`{f}`" for f in texts if f != root_file) or "none"),
             f"- solver: {', '.join(f'{k} {v}' for k, v in solver.items())}",
             f"- blocks: {len(tr.records)}: " + ", ".join(f"{counts.get(o, 0)} {o}" for o in OUTCOMES), ""]
    refused = [r for r in tr.records if r.outcome == "refused"]
    if refused:
        lines += ["## Not translated", "",
                  "Each is a `Placeholder` block in the diagram: `quadflow check` refuses it, naming its path. "
                  "Substitute a quadflow block with `--map NAME=Type` (or a mapping file), or replace it by hand.",
                  ""]
        lines += [f"- `{_cell(r.path)}` ({_cell(r.sl_type)}): {_cell(r.detail)}" for r in refused]
        lines.append("")
    if tr.undefined:
        lines += ["## Variables not defined", "",
                  "Used by blocks but defined neither in the model workspace nor in a --params file; give them "
                  "(--params file.mat, or in the diagram's parameters:) before running.", ""]
        lines += [f"- `{n}`" for n in sorted(tr.undefined)]
        lines.append("")
    lines += ["## Workspace", ""]
    if workspace:
        lines += [f"- `{k}`" for k in workspace]
    else:
        lines.append("- none")
    if skipped:
        lines += ["", "Not read (not numbers or text):", ""] + [f"- {_cell(s)}" for s in skipped]
    lines.append("")
    if notes or tr.notes:
        lines += ["## Notes", ""] + [f"- {_cell(n)}" for n in list(notes) + tr.notes] + [""]
    if tr.renames:
        lines += ["## Names changed", "", "| Simulink path | quadflow name |", "|---|---|"]
        lines += [f"| `{_cell(p)}` | `{q}` |" for p, q in tr.renames]
        lines.append("")
    lines += ["## Blocks", "", "| Simulink path | Simulink type | outcome | quadflow |", "|---|---|---|---|"]
    lines += [f"| `{_cell(r.path)}` | {_cell(r.sl_type)} | {r.outcome} | {_cell(r.detail)} |" for r in tr.records]
    lines += ["", "## Counts by type", "", "| Simulink type | blocks | " + " | ".join(OUTCOMES) + " |",
              "|---|---|" + "---|" * len(OUTCOMES)]
    by_type: dict = defaultdict(Counter)
    for r in tr.records:
        by_type[r.sl_type][r.outcome] += 1
    for t in sorted(by_type):
        c = by_type[t]
        lines.append(f"| {_cell(t)} | {sum(c.values())} | " + " | ".join(str(c.get(o, 0)) for o in OUTCOMES) + " |")
    return "\n".join(lines) + "\n"


def summary_lines(sl, path, tr, root_file: str, outdir, solver_notes: list) -> list[str]:
    counts = Counter(r.outcome for r in tr.records)
    out = [f"imported {path.name} (Simulink {sl.version or '?'}, {sl.layout}) into {outdir}/{root_file}",
           f"  {len(tr.records)} blocks: " + ", ".join(f"{counts.get(o, 0)} {o}" for o in OUTCOMES)]
    for r in tr.records:
        if r.outcome == "refused":
            out.append(f"  refused: {r.path} ({r.sl_type}): {r.detail}")
        elif r.outcome == "substituted":
            out.append(f"  substituted: {r.path}: {r.detail}")
    for n in sorted(tr.undefined):
        out.append(f"  undefined variable: {n} (give it with --params or in the diagram's parameters)")
    for n in solver_notes:
        out.append(f"  note: {n}")
    if tr.renames:
        out.append(f"  {len(tr.renames)} names changed to quadflow's rules (listed in import-report.md)")
    out.append(f"  report: {outdir}/import-report.md")
    return out
