"""The multiplication counts of docs/design.md §2, including the paper's own figures."""

from fpga_sim import conventional_multiplications, our_multiplications, paper_multiplications


def test_conventional_count_reproduces_the_paper():
    assert conventional_multiplications(3) == 87_702
    assert conventional_multiplications(1) == 4864 + 5776


def test_paper_reduced_count_reproduces_figure_9():
    assert paper_multiplications(3) == 10_782
    assert paper_multiplications(64) == 2_057_088


def test_our_count_drops_the_redundant_products():
    assert our_multiplications(3) == 6_336
    assert our_multiplications(64) == 1_048_704
    # A 20-feature map (N = 133) costs more only through the L rows.
    assert our_multiplications(16, 133) - our_multiplications(16, 13) == 78 * 120 * 16
