"""The documentation keeps its promises: links resolve, the README is a user's page, and the
tables that document a contract agree with the code they describe."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from youbot_logs.config import Config
from youbot_logs.log.topics import TOPICS
from youbot_logs.presets import PRESETS

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
PAGES = [README, *sorted(DOCS.glob("*.md"))]

_LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
_FENCE = re.compile(r"```.*?```", re.S)


def _prose(path: Path) -> str:
    """The page without its code blocks (a link inside a shell snippet is not a link)."""
    return _FENCE.sub("", path.read_text(encoding="utf-8"))


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    return {_anchor(m.group(1)) for m in re.finditer(r"^#{1,6} (.+)$", _prose(path), re.MULTILINE)}


def _table(path: Path, section: str) -> list[list[str]]:
    """The rows (cells stripped) of the first Markdown table under heading ``section``."""
    text = path.read_text(encoding="utf-8")
    part = text.split(section, 1)[1]
    rows: list[list[str]] = []
    for line in part.splitlines()[1:]:
        if line.startswith("|"):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
        elif rows:
            break
    assert len(rows) > 2, f"no table under {section!r} in {path.name}"
    return rows[2:]  # past the header and the --- line


def _code(cell: str) -> str:
    m = re.fullmatch(r"`([^`]*)`(?: .*)?", cell)
    assert m, f"expected a `code` cell, got {cell!r}"
    return m.group(1)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_link_resolves(page: Path) -> None:
    """Every relative link and image of the README and docs/ names a file of the repository
    (and an anchor that exists there); nothing points outside the tree."""
    tracked = set(
        subprocess.run(
            ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.splitlines()
    )
    for target in _LINK.findall(_prose(page)):
        if re.match(r"[a-z]+:", target):
            assert target.startswith("https://"), f"{page.name}: {target}"
            continue
        file, _, anchor = target.partition("#")
        dest = (page.parent / file).resolve() if file else page
        assert dest.is_relative_to(ROOT), f"{page.name}: {target} leaves the repository"
        rel = dest.relative_to(ROOT).as_posix()
        assert dest.exists() and (rel in tracked or dest.is_dir()), f"{page.name}: {target}"
        if anchor:
            assert anchor in _anchors(dest), f"{page.name}: no heading for #{anchor} in {rel}"


def test_readme_is_a_users_page() -> None:
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 450, f"README.md has {len(lines)} lines (at most 450)"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_lab_notebook(page: Path) -> None:
    """Pages for users: nothing about how the project is developed (sessions, issue numbers),
    and no file that is not in the repository."""
    text = page.read_text(encoding="utf-8")
    ordinal = r"(first|second|third|fourth|fifth|sixth|seventh|eighth|ninth|tenth|\d+(st|nd|rd|th))"
    for pattern in (
        rf"\b{ordinal} session\b",
        r"\bthis session\b",
        r"\bissues? #?\d+\b",
    ):
        hit = re.search(pattern, text, re.IGNORECASE)
        assert hit is None, f"{page.name}: {hit.group(0)!r}"
    for name in ("DESIGN" + ".md", "CONTRACTS" + ".md"):  # files that are not in the repository
        assert name not in text, name


def test_no_reference_to_a_design_file_outside_the_repository() -> None:
    """Every reference to the design notes and the contracts points to docs/design.md, which is
    in the tree."""
    for name in ("DESIGN" + ".md", "CONTRACTS" + ".md"):
        out = subprocess.run(
            ["git", "grep", "-n", "-I", name, "--", ".", ":!tests/test_docs.py"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=False,
        ).stdout
        assert out == "", out


def test_topic_table_is_the_topics_of_the_code() -> None:
    rows = _table(DOCS / "log-format.md", "## Topics")
    documented = {_code(r[0]): _code(r[1]) for r in rows}
    assert list(documented) == list(TOPICS), "topics or their order differ from log/topics.py"
    for topic, spec in TOPICS.items():
        assert documented[topic] == spec.type_name, topic


def test_configuration_page_has_every_key_and_default() -> None:
    text = (DOCS / "configuration.md").read_text(encoding="utf-8")
    rows = [
        [c.strip() for c in line.strip().strip("|").split("|")]
        for line in text.splitlines()
        if re.match(r"\| `[a-z_]+\.[a-z_0-9]+` \|", line)
    ]
    documented = {_code(r[0]): _code(r[1]) for r in rows}
    flat = Config().flat()
    assert list(documented) == list(flat), "keys (or their order) differ from config.py"

    def toml(v: object) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        return f'"{v}"' if isinstance(v, str) else repr(v)

    for key, value in flat.items():
        assert documented[key] == toml(value), key


def test_best_stack_table_is_the_preset() -> None:
    rows = _table(DOCS / "explore-stack.md", "## The keys of the best stack")
    defaults = Config().flat()
    documented = {}
    for r in rows:
        m = re.fullmatch(r"(\S+) \((\S+)\)", r[1])
        assert m, r
        documented[_code(r[0])] = (m.group(1), m.group(2))
    best = PRESETS["best"]
    assert set(documented) == set(best)

    def text(v: object) -> str:
        return str(v).lower() if isinstance(v, bool) else str(v)

    for key, (default, preset) in documented.items():
        assert (
            float(default) == defaults[key] if _number(default) else default == text(defaults[key])
        ), key
        assert float(preset) == best[key] if _number(preset) else preset == text(best[key]), key


def _number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def test_replay_json_keys_are_documented() -> None:
    from youbot_logs.replay.summary import ReplaySummary

    text = " ".join((DOCS / "replay.md").read_text(encoding="utf-8").split())
    part = text.split("`--json`: one object with the keys", 1)[1].split("(and", 1)[0]
    documented = re.findall(r"`([a-z_]+)`", part)
    fields = [f for f in ReplaySummary.__dataclass_fields__]
    assert sorted(documented) == sorted(fields)


def test_every_help_fits_80_columns() -> None:
    """`--help` of every command reads on an 80-column terminal (no line rich or argparse
    cannot fold)."""
    commands = [
        [],
        *([c] for c in ("record", "replay", "view", "info", "export", "recover", "compare")),
        ["config"],
        ["campaign", "record"],
        ["campaign", "replay"],
        ["campaign", "branch"],
        ["branch"],
    ]
    env = {**os.environ, "COLUMNS": "80"}
    for argv in commands:
        out = subprocess.run(
            [sys.executable, "-m", "youbot_logs.cli", *argv, "--help"],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        wide = [line for line in out.splitlines() if len(line) > 80]
        assert not wide, (argv, wide)


def test_design_layers_are_the_import_contract() -> None:
    """The layers table of docs/design.md is the layers contract import-linter checks."""
    import tomllib

    rows = _table(DOCS / "design.md", "## 3. Layers and what each may import")
    documented: list[set[str]] = []
    for r in rows:
        if r[0] == "display":  # a layer inside youbot_logs.replay (its own contract)
            continue
        names = re.findall(r"`(?:youbot_logs\.)?([a-z_]+)`", r[1])
        documented.append(set(names) - {"display"})
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    contracts = pyproject["tool"]["importlinter"]["contracts"]
    top = next(
        c for c in contracts if c["type"] == "layers" and c.get("containers") == ["youbot_logs"]
    )
    layers = [{n.strip() for n in re.split(r"[:|]", layer)} for layer in top["layers"]]
    assert documented == layers
