"""The supervisor study's published numbers cannot drift from the code: the pinned subset
(diagrams/studies/indoor_supervisor_pin.yaml, fixed seeds) is flown again and its conclusion and primary table
must be the lines docs/supervisor-study.md publishes under 'Pinned subset', character for character."""
from __future__ import annotations

from quadflow.runner.paper import supervisor_study as ss


def published() -> list[str]:
    lines = ss.DOCS.read_text().splitlines()
    i = lines.index("## Pinned subset")
    body = [x for x in lines[i + 1:] if x.strip()]
    return body[1:]                        # after the paragraph that says what the section is


def test_the_pinned_subset_reproduces_the_published_numbers(tmp_path):
    md = ss.run(ss.PIN_STUDY, tmp_path / "pin", workers=2, figures=False).read_text()
    assert ss.pinned_lines(md) == published()


def test_the_published_pinned_section_holds_the_verdicts_and_the_oracle():
    text = "\n".join(published())
    assert "cross-track RMS (cm):" in text and "crash rate (share of flights):" in text
    assert "oracle - supervisor" in text and "| stable_x | cross-track RMS (cm) |" in text
