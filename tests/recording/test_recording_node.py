"""An independent reader: @mcap/core, the TypeScript MCAP library Foxglove uses.

Needs ``node`` and the packages of ``.ci/install_node_tools.sh`` in ``$MCAP_NODE_MODULES``
(default ``.ci/node_modules``); skipped otherwise.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from study.recording import EVENTS_TOPIC, read_topics
from tests.helpers import FORCE, METADATA, PROTOCOL, SAMPLES, STATE, Sessions

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
SCRIPT = HERE / "validate_mcap.mjs"
MODULES = Path(os.environ.get("MCAP_NODE_MODULES") or REPO / ".ci" / "node_modules")
NODE = shutil.which("node")


def _missing() -> str | None:
    if NODE is None:
        return "node is not installed"
    if not (MODULES / "@mcap" / "core" / "package.json").is_file():
        return (f"@mcap/core not found in {MODULES} (run .ci/install_node_tools.sh or set "
                "MCAP_NODE_MODULES)")
    return None


pytestmark = pytest.mark.skipif(_missing() is not None, reason=_missing() or "")


def _validate(path: Path) -> dict:
    env = {**os.environ, "MCAP_NODE_MODULES": str(MODULES)}
    done = subprocess.run([NODE, str(SCRIPT), str(path)], capture_output=True, text=True,
                          env=env, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    return json.loads(done.stdout)


@pytest.mark.parametrize("compression, chunk_size", [("zstd", 8 * 1024 * 1024),
                                                      ("none", 8 * 1024 * 1024),
                                                      ("zstd", 4096)])
def test_mcap_core_reads_the_file(sessions, compression, chunk_size):
    if compression == "zstd" and not (MODULES / "@foxglove" / "wasm-zstd").is_dir():
        pytest.skip(f"@foxglove/wasm-zstd not found in {MODULES}")
    path = sessions.write("a.mcap", compression=compression, chunk_size=chunk_size)
    result = _validate(path)
    counts = {EVENTS_TOPIC: 6, STATE: 3 * SAMPLES, FORCE: 3 * SAMPLES}
    assert result["stream"]["done"] is True
    assert result["stream"]["messages"] == counts
    assert result["indexed"]["messages"] == counts
    assert result["indexed"]["logTimeOrder"] is True
    assert result["indexed"]["dataSectionCrcChecked"] is True
    stats = result["indexed"]["statistics"]
    assert stats["messageCount"] == sum(counts.values())
    assert stats["channelMessageCounts"] == {"1": 6, "2": 3 * SAMPLES, "3": 3 * SAMPLES}
    assert (stats["messageStartTime"], stats["messageEndTime"]) == (0, Sessions.end_ns(2))
    assert [c["topic"] for c in result["indexed"]["channels"]] == [EVENTS_TOPIC, STATE, FORCE]
    assert [c["messageEncoding"] for c in result["indexed"]["channels"]] == [
        "json", "protobuf", "protobuf"]
    assert [s["encoding"] for s in result["indexed"]["schemas"]] == [
        "jsonschema", "protobuf", "protobuf"]
    assert result["indexed"]["metadata"] == {"session": METADATA}
    assert result["indexed"]["attachments"] == [{
        "name": "protocol.yaml", "mediaType": "application/yaml", "logTime": 0, "createTime": 0,
        "text": PROTOCOL}]
    if chunk_size == 4096:
        assert result["indexed"]["chunkCount"] > 3
    else:
        assert result["indexed"]["chunkCount"] == 3  # one per ended trial
    frames = read_topics(path)
    first_state = frames[STATE].iloc[0].drop("log_time_ns").to_dict()
    assert result["firstMessage"][STATE] == first_state
    assert result["firstMessage"][EVENTS_TOPIC] == Sessions.event("trial_start", 0)


def test_mcap_core_rejects_an_unfinished_file(sessions):
    """Sanity check of the check: a file cut before its footer does not validate."""
    writer = sessions.open("a.mcap", compression="none")
    sessions.write_trial(writer, 0)
    done = subprocess.run([NODE, str(SCRIPT), str(writer.path)], capture_output=True,
                          text=True, env={**os.environ, "MCAP_NODE_MODULES": str(MODULES)},
                          timeout=120)
    writer.close()
    assert done.returncode == 1 and "error" in json.loads(done.stdout)
