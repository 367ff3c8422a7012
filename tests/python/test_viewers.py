"""Viewers: MCAP for Foxglove, XDMF for ParaView, POV-Ray renders, plots.

Runs the example-configuration scene (five walls of every kind of primitive) for a few frames
with `formats = ["hdf5", "mcap"]`, then:
- reads the MCAP file with the `mcap` reader library: every message decodes as JSON, the schema
  names are Foxglove's, each SceneUpdate holds one sphere per particle, a sample SceneUpdate and
  FrameTransform validate against Foxglove's JSON Schemas, and the summary has chunk indexes;
- parses the XDMF beside the HDF5 file and checks every dataset it references exists with the
  shape it declares; opens it with ParaView's pvpython when installed;
- renders a frame with POV-Ray (when installed: .ci/run installs it) to a non-blank PNG;
- plots the observables to a PNG.
"""
import json
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

import dem

ROOT = Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "dem-cli"
SCHEMAS = ROOT / "crates" / "dem-core" / "src" / "output" / "schemas"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("viewers")
    subprocess.run(
        [str(CLI), "run", str(ROOT / "scenes" / "example-configuration.toml"), "--out", str(out), "--quiet",
         "--set", "simulation.duration=0.05", "--set", "output.interval=0.01", "--set", 'output.formats=["hdf5", "mcap"]',
         "--set", "output.color-by=height"],
        check=True,
    )
    return out / "example-configuration"


def test_mcap_reads_back_with_foxglove_schemas(run):
    scene_schema = json.loads((SCHEMAS / "SceneUpdate.json").read_text())
    tf_schema = json.loads((SCHEMAS / "FrameTransform.json").read_text())
    n = len(dem.load(f"{run}.h5").radii)
    counts = {}
    with open(f"{run}.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and len(summary.chunk_indexes) >= 1, "chunked and indexed"
        names = {s.name: s.encoding for s in summary.schemas.values()}
        assert names["foxglove.SceneUpdate"] == "jsonschema" and names["foxglove.FrameTransform"] == "jsonschema"
        sample = {}
        for schema, channel, message in reader.iter_messages():
            assert channel.message_encoding == "json"
            body = json.loads(message.data)  # every message decodes
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/scene":
                particles = [e for e in body["entities"] if e["id"] == "particles"][0]
                assert len(particles["spheres"]) == n, "one sphere per particle"
                walls = [e for e in body["entities"] if e["id"].startswith("wall/")]
                assert len(walls) == 5 and all(len(w["triangles"][0]["points"]) % 3 == 0 for w in walls)
                sample.setdefault("scene", body)
                sample["last"] = body
            elif channel.topic == "/tf":
                sample.setdefault("tf", body)
            elif channel.topic == "/stats":
                assert {"time", "kinetic_energy", "total_energy", "contacts"} <= set(body)
    assert counts == {"/scene": 6, "/tf": 6, "/stats": 6}
    jsonschema.validate(sample["scene"], scene_schema)
    jsonschema.validate(sample["tf"], tf_schema)
    # colour by height: the grains start spread over 0.3 m of height, so many colours
    def colors(body):
        return {tuple(s["color"].values()) for s in [e for e in body["entities"] if e["id"] == "particles"][0]["spheres"]}

    assert len(colors(sample["scene"])) > 50 and len(colors(sample["last"])) > 50


def test_xdmf_references_existing_datasets_of_the_right_shapes(run):
    xmf = Path(f"{run}.xmf")
    root = ET.parse(xmf).getroot()
    grids = root.findall("./Domain/Grid/Grid")
    with h5py.File(f"{run}.h5", "r") as h5:
        frames, n = h5["particles/all/position/value"].shape[:2]
        assert len(grids) == frames == 6
        times = [float(g.find("Time").get("Value")) for g in grids]
        np.testing.assert_allclose(times, h5["particles/all/position/time"][:], rtol=1e-12)
        checked = 0
        for item in root.iter("DataItem"):
            if item.get("Format") != "HDF":
                continue
            fname, path = item.text.strip().split(":", 1)
            assert fname == xmf.with_suffix(".h5").name
            dims = tuple(int(x) for x in item.get("Dimensions").split())
            assert h5[path].shape == dims, (path, h5[path].shape, dims)
            checked += 1
        assert checked == frames * 6
        assert grids[0].find("Topology").get("NumberOfElements") == str(n)


@pytest.mark.skipif(shutil.which("pvpython") is None, reason="ParaView's pvpython is not installed (Debian: apt-get install paraview)")
def test_paraview_opens_the_xdmf(run):
    script = f"from paraview.simple import *\nr = XDMFReader(FileNames=['{run}.xmf'])\nr.UpdatePipeline()\nprint('POINTS', r.GetDataInformation().GetNumberOfPoints())\n"
    out = subprocess.run(["pvpython", "-c", script], capture_output=True, text=True, timeout=300)
    n = len(dem.load(f"{run}.h5").radii)
    assert f"POINTS {n}" in out.stdout, out.stdout + out.stderr


@pytest.mark.skipif(shutil.which("povray") is None, reason="povray is not installed (Debian: apt-get install povray; .ci/run installs it)")
def test_povray_render_is_not_blank(run, tmp_path):
    res = subprocess.run([str(CLI), "render", f"{run}.h5", "--frame", "2", "--out", str(tmp_path), "--width", "320", "--height", "240"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    png = tmp_path / "example-configuration-frame00002.png"
    pov = png.with_suffix(".pov").read_text()
    assert pov.count("sphere {") == 1200 and pov.count("mesh2 {") == 4  # the transparent floor is left out
    import matplotlib.image

    img = matplotlib.image.imread(png)
    assert img.shape[:2] == (240, 320)
    assert img[..., :3].std() > 0.05, "the image is blank"


def test_render_errors_are_clear(run, tmp_path):
    res = subprocess.run([str(CLI), "render", f"{run}.h5", "--frame", "99", "--out", str(tmp_path)], capture_output=True, text=True)
    assert res.returncode == 2 and "frame 99 does not exist: the file has 6 frames" in res.stderr
    res = subprocess.run([str(CLI), "render", f"{run}.h5", "--camera", "1,2", "--out", str(tmp_path)], capture_output=True, text=True)
    assert res.returncode == 2 and "--camera takes three" in res.stderr


def test_plot_writes_a_png(run, tmp_path):
    out = dem.plot(f"{run}.h5", str(tmp_path / "obs.png"))
    assert Path(out).stat().st_size > 10_000
    res = subprocess.run(["python", "-m", "dem", "plot", f"{run}.h5", "-o", str(tmp_path / "obs2.png")], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
