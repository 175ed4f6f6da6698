"""Crafted files: run.mcap attachments and channels made by someone else, deeply nested TOML,
URDFs whose XML means more than it says. Each gets a clear message and exit 2, never a traceback,
and nothing is written outside the places the command names."""

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

from pipeline.cli import main

from arms import PAPER, write_urdf
from specs import SHORT, write_spec


def rewrite_mcap(source, target, *, attachment_name=None, attachment_data=None, schema_data=None, message_data=None):
    """A copy of ``source`` with some records replaced: the URDF attachment's name or bytes, one schema's bytes
    ({schema name: bytes}), or the payload of every message on some topics ({topic: bytes})."""
    with open(source, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = list(reader.iter_messages())
        attachments = list(reader.iter_attachments())
        metadata = list(reader.iter_metadata())
    with open(target, "wb") as out:
        writer = Writer(out)
        writer.start(profile="", library="crafted")
        schema_ids = {}
        for sid, schema in summary.schemas.items():
            data = (schema_data or {}).get(schema.name, schema.data)
            schema_ids[sid] = writer.register_schema(schema.name, schema.encoding, data)
        channel_ids = {}
        for cid, channel in summary.channels.items():
            channel_ids[cid] = writer.register_channel(
                channel.topic, channel.message_encoding, schema_ids[channel.schema_id], dict(channel.metadata)
            )
        for _, channel, message in messages:
            data = (message_data or {}).get(channel.topic, message.data)
            writer.add_message(channel_ids[channel.id], message.log_time, data, message.publish_time)
        for a in attachments:
            urdf = a.name.endswith(".urdf")
            name = attachment_name if attachment_name and urdf else a.name
            data = attachment_data if attachment_data is not None and urdf else a.data
            writer.add_attachment(a.create_time, a.log_time, name, a.media_type, data)
        for m in metadata:
            writer.add_metadata(m.name, dict(m.metadata))
        writer.finish()


@pytest.mark.parametrize(
    "name", ["ABSOLUTE/escaped.urdf", "../../../escaped.urdf", "../../.urdf", "a/../../escaped.urdf"]
)
def test_a_crafted_attachment_name_cannot_leave_the_scratch_folder(tmp_path, short_run, name, monkeypatch):
    _, run, _ = short_run
    folder = tmp_path / "deep" / "er" / "run"
    folder.mkdir(parents=True)
    target = tmp_path / "outside"
    target.mkdir()
    name = name.replace("ABSOLUTE", str(target))
    monkeypatch.chdir(tmp_path)
    rewrite_mcap(run / "run.mcap", folder / "run.mcap", attachment_name=name)
    before = {p for p in tmp_path.rglob("*")}
    assert main(["replay", str(folder), "--rerun", "save"]) == 0
    after = {p for p in tmp_path.rglob("*")}
    assert after - before == {folder / "replay.rrd"}  # the replay, and nothing where the name points
    assert not (target / "escaped.urdf").exists()


@pytest.mark.parametrize(
    "craft, channel",
    [
        ({"schema_data": {"pipeline.ArmState": b"\x0a\xff\xff garbage"}}, "/simulation/initial/state"),
        ({"schema_data": {"foxglove.Log": b"\x00" * 3_000_000}}, "/events"),
        ({"message_data": {"/simulation/initial/state": b"\xff\xff\xff\xff"}}, "/simulation/initial/state"),
        ({"message_data": {"/loop_search/newton": b"\x08"}}, "/loop_search/newton"),
    ],
)
def test_hostile_mcap_content_is_bad_input_that_names_the_channel(capsys, tmp_path, short_run, craft, channel):
    _, run, _ = short_run
    folder = tmp_path / "crafted"
    folder.mkdir()
    rewrite_mcap(run / "run.mcap", folder / "run.mcap", **craft)
    assert main(["replay", str(folder), "--rerun", "save"]) == 2
    err = capsys.readouterr().err
    assert channel in err and "Traceback" not in err, err
    assert sorted(p.name for p in folder.iterdir()) == ["run.mcap"]  # no half replay


@pytest.mark.parametrize("topic", ["/simulation/initial/state", "/maps/grid", "/events", "/loop_search/newton"])
def test_empty_messages_replay_or_are_refused_naming_the_channel(capsys, tmp_path, short_run, topic):
    """An empty payload decodes to a message of defaults: either it still draws, or the replay says where."""
    _, run, _ = short_run
    folder = tmp_path / "empty"
    folder.mkdir()
    rewrite_mcap(run / "run.mcap", folder / "run.mcap", message_data={topic: b""})
    code = main(["replay", str(folder), "--rerun", "save"])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if code == 0:
        assert (folder / "replay.rrd").is_file()
    else:
        assert code == 2 and topic.rsplit("/", 1)[0] in err, err
        assert sorted(p.name for p in folder.iterdir()) == ["run.mcap"]


@pytest.mark.parametrize("where", ["[loop]\nphi = {nested}", "[experiment]\nname = 'x'\n[start]\ntheta = {nested}"])
def test_deeply_nested_toml_is_bad_input(capsys, tmp_path, where):
    nested = "[" * 2000 + "]" * 2000
    spec = write_spec(tmp_path, SHORT + "\n" + where.format(nested=nested).replace("[loop]", "[extra]") + "\n")
    assert main(["run", str(spec), "--rerun", "off", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert "nested" in err and "Traceback" not in err and not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    "edit, needle",
    [
        (
            lambda t: t.replace(
                '<?xml version="1.0"?>', '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY m "20">]>'
            ).replace('<mass value="20.0"/>', '<mass value="&m;"/>'),
            "DTD",
        ),
        (lambda t: t.replace('<?xml version="1.0"?>', '<?xml version="1.0"?>\n<!DOCTYPE robot SYSTEM "x.dtd">'), "DTD"),
    ],
)
def test_urdfs_with_a_dtd_are_refused(capsys, tmp_path, no_figure_worker, edit, needle):
    path = write_urdf(PAPER, tmp_path / "arm.urdf")
    path.write_text(edit(path.read_text()))
    assert main(["robot", str(path)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err, err


def test_a_moving_link_without_inertial_is_refused_like_a_zero_mass(capsys, tmp_path):
    path = write_urdf(PAPER, tmp_path / "arm.urdf")
    text = path.read_text()
    start = text.index('<link name="link2">')
    end = text.index("</link>", start)
    body = text[start:end]
    path.write_text(text.replace(body, body[: body.index("<inertial>")] + body[body.index("</inertial>") + 11 :]))
    assert main(["robot", str(path)]) == 2
    err = capsys.readouterr().err
    assert "link2" in err and "inertial" in err and "Traceback" not in err, err


def test_a_vanishing_mass_is_refused(capsys, tmp_path):
    path = write_urdf(PAPER, tmp_path / "arm.urdf", break_mass=(2, 1e-300))
    assert main(["robot", str(path)]) == 2
    err = capsys.readouterr().err
    assert "link2" in err and "mass" in err and "Traceback" not in err, err


def test_the_base_link_as_end_effector_is_a_spec_error(capsys, tmp_path, no_figure_worker):
    spec = write_spec(tmp_path, SHORT.replace('end_effector = "end_effector"', 'end_effector = "base"'))
    out = tmp_path / "run"
    assert main(["run", str(spec), "--rerun", "off", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "robot.end_effector" in err and "base" in err and "Traceback" not in err, err
    assert not out.exists()


def test_a_crafted_urdf_cannot_make_the_replay_read_a_local_file_as_a_mesh(tmp_path, short_run, monkeypatch):
    """The attached URDF names a file outside the run as a link's mesh: the viewer is given the URDF without it
    (the link's box kept), so the replay reads nothing of that file."""
    from pipeline.records import rerun as rerun_module

    _, run, _ = short_run
    secret = tmp_path / "secret.stl"
    secret.write_bytes(b"solid secret")
    from pipeline.records.mcap_reader import read_run

    _, original = read_run(run / "run.mcap").urdf
    crafted = original.replace(
        b"<visual>", f'<visual><geometry><mesh filename="{secret}"/></geometry></visual><visual>'.encode(), 1
    )
    assert crafted != original
    folder = tmp_path / "crafted"
    folder.mkdir()
    rewrite_mcap(run / "run.mcap", folder / "run.mcap", attachment_data=crafted)
    seen = []
    real = rerun_module.RerunRecorder.__init__

    def spy(self, *args, **kwargs):
        seen.append(kwargs["urdf"].read_text())
        real(self, *args, **kwargs)

    monkeypatch.setattr(rerun_module.RerunRecorder, "__init__", spy)
    assert main(["replay", str(folder), "--rerun", "save"]) == 0
    assert seen and "mesh" not in seen[0] and str(secret) not in seen[0] and "<box" in seen[0]
