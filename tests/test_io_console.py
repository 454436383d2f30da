"""Console messages in words, and a progress bar that ends at exactly 100 % without warnings."""

from __future__ import annotations

import io
import warnings

import pytest

from jsph.io.console import ProgressBar, adjusted_message, overflow_message, validation_skipped_message


def test_overflow_message_in_words():
    msg = overflow_message(32, 40, 0.0158123, what="neighbours per particle")
    assert msg == "neighbour list full (32 per particle) at t = 0.01581 s: enlarged to 40, rerunning the last chunk"
    other = overflow_message(32, 32, 0.5, what="cell/leaf occupancy")
    assert "cell/leaf occupancy" in other and "still 32" in other and "(13, 0.0158" not in other
    both = overflow_message(32, 40, 0.5, what="neighbours per particle, cell/leaf occupancy")
    assert "enlarged to 40" in both and "also enlarged: cell/leaf occupancy" in both


def test_adjusted_message():
    assert adjusted_message("dx", 0.006, 0.006) is None
    msg = adjusted_message("dx", 0.006, 0.05715 / 10, "the column width a = 0.05715 is a whole number of particles")
    assert msg == "dx 0.006 was adjusted to 0.005715 (the column width a = 0.05715 is a whole number of particles)"


def test_validation_skipped_message():
    msg = validation_skipped_message(FileNotFoundError("reference data not found"))
    assert msg.startswith("validation skipped: reference data not found") and "JSPH_REFERENCE" in msg


@pytest.mark.parametrize("times", [[0.3, 0.6, 0.9, 1.2000001], [0.5, 1.0], [1.05]])
def test_progress_ends_at_100_percent_without_warning(times):
    out = io.StringIO()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a TqdmWarning (clamping frac) would raise here
        bar = ProgressBar(1.0, file=out, notebook=False)
        for t in times:
            bar.update_to(t)
        assert bar.bar.n <= bar.total
        bar.close(times[-1])
    text = out.getvalue()
    assert "100%" in text.replace(" ", "") and "t=1/1 s" in text
    assert "-" not in text.split("<")[-1].split("]")[0], "no negative ETA"


def test_progress_disabled_prints_messages():
    out = io.StringIO()
    bar = ProgressBar(1.0, enabled=False, file=out)
    bar.update_to(0.5)
    bar.write("hello")
    bar.close(1.0)
    assert out.getvalue() == "hello\n"
