"""A reader of the results page (``noisy-leaderboard --results``): its sections as data, and
checks of every number of its tables against the result files, written apart from the page's
code (own column names, own means, rounding read off the shown text).

A page is ``{heading: {"tables": [...], "images": [src], "raw": text}}``; a table is ``{"attrs",
"headers", "rows"}``, a row a list of ``{"attrs", "text"}`` cells. ``parse`` makes it from the
HTML, ``BROWSER_SCRIPT`` in a browser from the rendered DOM.
"""

from __future__ import annotations

import json
import re
import statistics
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

Page = dict[str, dict[str, Any]]

BROWSER_SCRIPT = """
const attrs = e => Object.fromEntries(Array.from(e.attributes).map(a => [a.name, a.value]));
return Object.fromEntries(Array.from(document.querySelectorAll('body > section')).map(s => [
  s.querySelector('h2').textContent,
  {tables: Array.from(s.querySelectorAll('table')).map(t => ({
     attrs: attrs(t), headers: Array.from(t.querySelectorAll('th')).map(th => th.textContent),
     rows: Array.from(t.querySelectorAll('tr')).filter(tr => tr.querySelector('td')).map(
       tr => Array.from(tr.querySelectorAll('td')).map(td => ({attrs: attrs(td), text: td.textContent})))})),
   images: Array.from(s.querySelectorAll('img')).map(i => i.getAttribute('src')),
   raw: s.querySelector('details.raw pre') ? s.querySelector('details.raw pre').textContent : null}]));
"""


class _Reader(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.page: Page = {}
        self.section: dict[str, Any] | None = None
        self.text: list[str] | None = None
        self.cell: dict[str, Any] | None = None
        self.where = ""

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        values = {k: v or "" for k, v in attrs}
        if tag == "section":
            self.section = {"tables": [], "images": [], "raw": None}
        elif self.section is None:
            return
        elif tag in ("h2", "th", "td", "pre"):
            self.text, self.where = [], tag
            self.cell = {"attrs": values} if tag == "td" else None
        elif tag == "table":
            self.section["tables"].append({"attrs": values, "headers": [], "rows": []})
        elif tag == "tr":
            self.section["tables"][-1]["rows"].append([])
        elif tag == "img":
            self.section["images"].append(values.get("src", ""))

    def handle_data(self, data: str) -> None:
        if self.text is not None:
            self.text.append(data)

    def handle_endtag(self, tag: str) -> None:
        if self.section is None or tag != self.where or self.text is None:
            if tag == "section" and self.section is not None:
                self.section = None
            return
        text, self.text = "".join(self.text), None
        if tag == "h2":
            self.page[text] = self.section
        elif tag == "th":
            self.section["tables"][-1]["headers"].append(text)
        elif tag == "td":
            self.section["tables"][-1]["rows"][-1].append({**self.cell, "text": text})
        elif tag == "pre":
            self.section["raw"] = text


def parse(html: str) -> Page:
    reader = _Reader()
    reader.feed(html)
    for section in reader.page.values():
        for table in section["tables"]:
            table["rows"] = [row for row in table["rows"] if row]
    return reader.page


def tables(section: dict[str, Any], kind: str) -> list[dict[str, Any]]:
    return [t for t in section["tables"] if kind in t["attrs"].get("class", "").split()]


def rows_by_header(table: dict[str, Any]) -> list[dict[str, str]]:
    return [dict(zip(table["headers"], (cell["text"] for cell in row), strict=True)) for row in table["rows"]]


# -- numbers as shown -------------------------------------------------------------------------
def digits(shown: str) -> int:
    return len(shown.split(".")[1]) if "." in shown else 0


def as_shown(value: float, shown: str) -> str:
    """``value`` rounded as ``shown`` is (fixed decimals, or e-notation)."""
    if "e" in shown:
        return f"{value:.{digits(shown.split('e')[0])}e}"
    return f"{value:.{digits(shown)}f}"


def spread(values: list[float], shown: str) -> str:
    """Mean ± sample std of ``values`` rounded as ``shown``; one value alone; – for none."""
    if not values:
        return "–"
    first = shown.split(" ± ")[0].split(" ")[0]
    if len(values) == 1:
        return as_shown(values[0], first)
    return f"{as_shown(statistics.mean(values), first)} ± {as_shown(statistics.stdev(values), first)}"


# -- the DMC evidence files -------------------------------------------------------------------
PROBE_KEYS = {
    "state from s": "mlp_r2_state_from_s", "state from z": "mlp_r2_state_from_z",
    "noise from s": "mlp_r2_noise_from_s", "noise from z": "mlp_r2_noise_from_z",
    "agent MSE, state image": "recon_mse_agent_from_state_image",
    "agent MSE, noise image": "recon_mse_agent_from_noise_image",
    "agent MSE, mean render": "recon_mse_agent_from_mean_render",
    "video MSE, state image": "recon_mse_video_from_state_image",
    "video MSE, noise image": "recon_mse_video_from_noise_image",
    "video MSE, mean frame": "recon_mse_video_from_mean_frame",
    "mask IoU": "recon_mask_iou", "mask mean": "recon_mask_mean", "image MSE": "recon_mse_observation",
}  # fmt: skip


def _runs(env: dict[str, Any], agent: str) -> tuple[list[dict], list[dict]]:
    runs = [r for r in env["runs"] if r["agent"] == agent]
    return runs, [r for r in runs if r["state"] == "done"]


def _expected_returns(env: dict[str, Any], agent: str, shown: dict[str, str]) -> dict[str, str]:
    runs, done = _runs(env, agent)
    random = {r["seed"]: r["final_return"] for r in _runs(env, "random")[1]}
    cpu = [r["cpu_seconds"] / 60 for r in done if r.get("cpu_seconds") is not None]
    cpu_text = spread(cpu, shown["CPU minutes"]) + (f" ({len(cpu)} of {len(done)})" if 0 < len(cpu) < len(done) else "")
    same = [random[r["seed"]] for r in done if r["seed"] in random] if agent != "random" else []
    return {
        "agent": agent, "seeds done": f"{len(done)} of {len(runs)}",
        "final return": spread([r["final_return"] for r in done], shown["final return"]),
        "random policy, same seeds": spread(same, shown["random policy, same seeds"]),
        "minutes": spread([r["train_and_eval_seconds"] / 60 for r in done], shown["minutes"]), "CPU minutes": cpu_text,
    }  # fmt: skip


def _expected_probes(env: dict[str, Any], agent: str, shown: dict[str, str]) -> dict[str, str]:
    probes = [r["probe"] for r in _runs(env, agent)[1] if r["probe"].get("supported")]
    expected = {"agent": agent} | ({"seeds probed": str(len(probes))} if "seeds probed" in shown else {})
    for header in shown.keys() & PROBE_KEYS.keys():
        values = [p[PROBE_KEYS[header]] for p in probes if isinstance(p.get(PROBE_KEYS[header]), int | float)]
        expected[header] = spread(values, shown[header])
    return expected


def evidence_mismatches(section: dict[str, Any], result: dict[str, Any]) -> list[str]:
    """Every cell of an evidence file's per-task tables against the file; each task and agent there."""
    problems = []
    for env_id, env in result["envs"].items():
        agents = list(dict.fromkeys(r["agent"] for r in env["runs"]))
        for kind, expect in (("returns", _expected_returns), ("probes", _expected_probes),
                             ("reconstruction", _expected_probes)):  # fmt: skip
            found = [t for t in tables(section, kind) if t["attrs"].get("data-env") == env_id]
            if len(found) != 1:
                problems.append(f"{env_id}: {len(found)} {kind} tables")
                continue
            rows = rows_by_header(found[0])
            if [row["agent"] for row in rows] != agents:
                problems.append(f"{env_id} {kind}: agents {[row['agent'] for row in rows]} != {agents}")
            for row in rows:
                if (want := expect(env, row["agent"], row)) != row:
                    problems.append(f"{env_id} {kind} {row['agent']}: {row} != {want}")
    return problems


def target_return_mismatches(section: dict[str, Any], result: dict[str, Any]) -> list[str]:
    """The targets' "final return above random" rows: each agent's mean over seeds 0-2 against the
    random policy's on the same seeds, from the file."""
    env = next(env for env_id, env in result["envs"].items() if "/CheetahRun-" in env_id)
    random = {r["seed"]: r["final_return"] for r in _runs(env, "random")[1]}
    problems, rows = [], [r for r in rows_by_header(tables(section, "targets")[0]) if "final return" in r["target"]]
    for row in rows:
        agent = row["target"].split(":")[0]
        finals = {r["seed"]: r["final_return"] for r in _runs(env, agent)[1] if r["seed"] in (0, 1, 2)}
        mine, theirs = (statistics.mean(v[s] for s in finals) for v in (finals, random))
        first, second = row["measured"].split(" vs ")
        if (as_shown(mine, first), as_shown(theirs, second)) != (first, second):
            problems.append(f"target of {agent}: {row['measured']} != {mine} vs {theirs}")
    return problems or ([] if rows else ["no return targets"])


def aggregate_mismatches(section: dict[str, Any], scores: dict[str, np.ndarray]) -> list[str]:
    """The aggregates table's point estimates against rliable's definitions computed here
    (``scores``: agent -> (seeds, tasks) of final return / maximum return), each inside its CI."""
    problems = []
    found = tables(section, "aggregates")
    if len(found) != 1:
        return [f"{len(found)} aggregates tables"]
    by_agent = {row["Agent"]: row for row in rows_by_header(found[0])}
    ours = scores.get("ours")
    for agent, matrix in scores.items():
        row = by_agent.pop(agent, None)
        if row is None:
            problems.append(f"{agent}: not in the aggregates")
            continue
        flat = matrix.flatten()
        wins = [np.mean(ours[:, t, None] > matrix[None, :, t]) + 0.5 * np.mean(ours[:, t, None] == matrix[None, :, t])
                for t in range(matrix.shape[1])] if ours is not None else []  # fmt: skip
        gap = np.mean(np.maximum(1 - flat, 0))
        want = {"IQM": stats.trim_mean(flat, 0.25), "mean": flat.mean(), "optimality gap": gap,
                "P(ours > X)": np.mean(wins) if wins else None}  # fmt: skip
        for header, text in row.items():
            name = header.removesuffix(" [95 % CI]")
            if name not in want or (agent == "ours" and name == "P(ours > X)"):
                continue
            point, low, high = map(float, re.findall(r"-?[\d.]+", text))
            if as_shown(want[name], text.split(" ")[0]) != text.split(" ")[0] or not low <= point <= high:
                problems.append(f"{agent} {name}: {text}, computed {want[name]}")
    return problems + [f"{agent}: in the aggregates, not among {list(scores)}" for agent in by_agent]


# -- the compact tables: every cell names its JSON path ---------------------------------------
def keyed_mismatches(section: dict[str, Any], result: dict[str, Any]) -> tuple[int, list[str]]:
    """(cells checked, problems): each ``data-key`` cell against the value at its path."""
    checked, problems = 0, []
    for table in section["tables"]:
        for row in table["rows"]:
            for cell in row:
                if "data-key" not in cell["attrs"]:
                    continue
                value: Any = result
                for key in json.loads(cell["attrs"]["data-key"]):
                    value = value[key]
                checked += 1
                if not _shows(value, cell["text"]):
                    problems.append(f"{cell['attrs']['data-key']}: shows {cell['text']!r}, the file has {value!r}")
    return checked, problems


def _shows(value: Any, text: str) -> bool:
    if value is None:  # the page's cell for null (leaderboard.results_compact.text)
        return text == "–"
    if isinstance(value, bool):
        return text == ("yes" if value else "no")
    if isinstance(value, list):
        return text in (str(len(value)), ", ".join(map(str, value)))
    if isinstance(value, int | float) and re.fullmatch(r"-?\d+(\.\d+)?(e[-+]\d+)?", text):
        return as_shown(value, text) == text
    return text == str(value)


def image_problems(section: dict[str, Any], out: Path) -> list[str]:
    """Each image of a section is a PNG file under ``out`` that decodes to a non-empty picture."""
    from PIL import Image

    problems = []
    for src in section["images"]:
        path = out / src
        try:
            with Image.open(path) as image:
                image.load()
                if image.format != "PNG" or min(image.size) < 10:
                    problems.append(f"{src}: {image.format} {image.size}")
        except OSError as error:
            problems.append(f"{src}: {error}")
    return problems


def read_results(folder: Path) -> dict[str, dict[str, Any]]:
    return {path.stem: json.loads(path.read_text(encoding="utf-8")) for path in sorted(folder.glob("*.json"))}


def page_from(out: Path) -> Page:
    return parse((out / "index.html").read_text(encoding="utf-8"))
