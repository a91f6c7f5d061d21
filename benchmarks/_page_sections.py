"""Labelled sections of the recorded closed-loop results page (benchmarks/recorded_closed_loop.py
`--add-section`): rows run separately, written into the page between markers without touching the rest, and
merged into the page's first table beside its own rows."""
from __future__ import annotations

from _recorded_rows import order_key

#: the labelled sections `--add-section` writes into the page beside its rows: name -> (heading, what it holds)
SECTIONS = {"band": ("The speed-band BA-FRS (bafrs:band), run separately",
                     ("The LOSO-calibrated speed-band BA-FRS (`bafrs:band`, 1.6 s ahead; [the speed band]"
                      "(../guide/real_people.md#a-speed-band-that-follows-the-person-bafrsband)) on the same windows "
                      "(`safeplan sweep recorded_exit_band`: its episodes of `recorded_exit`), run later than the "
                      "rows above and tabulated by the same code path. The sweep folders of the rows above are not "
                      "kept, so the page keeps those rows as written and adds these here. The single-speed BA-FRS "
                      "calibrated the same way (`bafrs`, LOSO) runs again beside the band, by the same code in the "
                      "same run: the difference between its rows here and its rows above is what the code changed "
                      "in between, and the band is compared with the rows of this section."))}
SECTION_START, SECTION_END = "<!-- section {}: start -->", "<!-- section {}: end -->"


def section_text(name: str, tables: list, command: str, date: str) -> str:
    """The Markdown of a labelled section: its heading (##), what it holds, the command and date, and every table
    as a ### subsection, between the markers SECTION_START / SECTION_END with the name."""
    heading, about = SECTIONS[name]
    lines = [SECTION_START.format(name), f"## {heading}", "", about, "", f"Command: `{command}` ({date}).", ""]
    for title, text in tables:
        lines += [f"### {title}", "", text, ""]
    return "\n".join(lines + [SECTION_END.format(name)]) + "\n"


def page_table(page: str, title: str) -> list:
    """The lines of the first Markdown table under the heading `## title` of a page (header, rule, rows); [] when
    the page has no such heading or table."""
    lines = page.splitlines()
    try:
        i = lines.index(f"## {title}")
    except ValueError:
        return []
    table = []
    for line in lines[i + 1:]:
        if line.startswith("## "):
            break
        if line.startswith("|"):
            table.append(line)
        elif table:
            break
    return table


def beside_page_rows(page: str, title: str, table: str, mark: str = ", this section") -> str:
    """The rows of `table` (Markdown, header + rule + rows) merged into the page's table under `## title` with the
    same header, each row in `order_key` order of its first four cells (predictor, calibration, horizon, planner;
    and the lead-in when the fifth column is 'lead-in (s)'),
    the calibration cell of each added row followed by `mark` (a configuration both in the page and in `table`
    keeps both rows, the page's first); '' when the page has no table with that header."""
    old, new = page_table(page, title), table.splitlines()
    if len(old) < 2 or len(new) < 2 or old[0] != new[0]:
        return ""
    cells = [c.strip() for c in old[0].strip("|").split("|")]
    if cells[:4] != ["predictor", "calibration", "horizon", "planner"]:
        return ""

    width = 5 if cells[4:5] == ["lead-in (s)"] else 4

    def key(line):
        return order_key(tuple(c.strip() for c in line.strip("|").split("|")[:width]))

    def marked(line):
        cells = line.split("|")
        cells[2] = f" {cells[2].strip()}{mark} "
        return "|".join(cells)
    rows = [(key(line), 0, line) for line in old[2:]] + [(key(line), 1, marked(line)) for line in new[2:]]
    return "\n".join(old[:2] + [line for _, _, line in sorted(rows, key=lambda r: r[:2])])


def insert_section(page: str, name: str, section: str) -> str:
    """The page with the section `name` replaced by `section`, or, the first time, inserted before the page's
    closing '## What is measured' (at the end without one). The rest of the page is kept as it is."""
    start, end = SECTION_START.format(name), SECTION_END.format(name)
    if start in page and end in page:
        a, b = page.index(start), page.index(end) + len(end)
        return page[:a] + section.rstrip("\n") + page[b:]
    marker = "\n## What is measured\n"
    if marker in page:
        a = page.index(marker) + 1
        return page[:a] + section + "\n" + page[a:]
    return page.rstrip("\n") + "\n\n" + section


