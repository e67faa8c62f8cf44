"""The bench report's per-job cycle table says which dv columns each job ran with
(DV_COLS, issue 13 item 6); results recorded before the field show '-'."""

from bench.report import md_cycles


def _row(**extra) -> dict:
    row = {"lanes": 36, "N": 13, "n": 64, "compute_cycles": 16_000,
           "lower_bound_compute_cycles": 15_000, "compute_over_bound": 16_000 / 15_000,
           "total_cycles": 17_000, "in_words": 3_000, "out_beats": 10_000,
           "paper_cycles_fig9": 2_057_088, "bit_exact_vs_block_augment": True}
    return {**row, **extra}


def test_cycle_table_shows_dv_cols():
    table = md_cycles([_row(dv_cols=0x007F), _row(n=8, dv_cols=0x1FFF), _row(n=1)])
    header, _, *rows = table.splitlines()
    columns = [c.strip() for c in header.strip("|").split("|")]
    at = columns.index("DV_COLS")
    cells = {int(r.strip("|").split("|")[2]): r.strip("|").split("|")[at].strip() for r in rows}
    assert cells == {64: "0x007f (6 skipped)", 8: "0x1fff (0 skipped)", 1: "-"}
