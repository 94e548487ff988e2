"""``i24-bag extract``: some topics' messages copied byte for byte into a new bag, with the
scenario's manifest and calibration beside them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from i24_msgs_py.bag import BagReader, BagWriter
from i24_msgs_py.bag_cli import main
from i24_msgs_py.cdr import encode_image_boxes_columns

_TYPE = "i24_msgs/msg/ImageBoxes"


def _bag(path: Path) -> Path:
    with BagWriter(path) as w:
        for topic in ("/a", "/b"):
            w.add_topic(topic, _TYPE)
        for k in range(30):
            n = k % 4
            data = encode_image_boxes_columns(k * 10**8, "P01C01", np.full((n, 8, 2), k),
                                              np.zeros(n), np.ones(n))
            w.write_raw("/a" if k % 3 else "/b", k * 10**8, data)
    (path / "manifest.json").write_text(json.dumps({"seed": 3}))
    (path / "calibration").mkdir()
    (path / "calibration" / "x.txt").write_text("cal")
    return path


def test_extract_copies_the_topics_messages_and_the_scenario_files(tmp_path, capsys):
    bag = _bag(tmp_path / "bag")
    out = tmp_path / "out"
    assert main([ "extract", str(bag), "--topics", "/b", "--out", str(out)]) == 0
    assert "extracted 10 messages on 1 topics" in capsys.readouterr().out
    want = [(m.log_time_ns, m.data) for m in BagReader(bag).messages(["/b"])]
    got = [(m.topic, m.log_time_ns, m.data) for m in BagReader(out).messages()]
    assert [(t, d) for _, t, d in got] == want and {g[0] for g in got} == {"/b"}
    assert BagReader(out).message_counts() == {"/b": 10}
    assert json.loads((out / "manifest.json").read_text()) == {"seed": 3}
    assert (out / "calibration" / "x.txt").read_text() == "cal"


def test_extract_of_a_missing_topic_is_a_clear_error(tmp_path, capsys):
    bag = _bag(tmp_path / "bag")
    assert main(["extract", str(bag), "--topics", "/nope", "--out",
                 str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "no topic /nope" in err and "/a" in err
    assert not (tmp_path / "out").exists()
