"""The Foxglove / PlotJuggler layouts reference only topics and fields the node publishes: committed files
are the generator's output, every path resolves to a field of the topic's message type, JointState
entries to the joints the node's encoder writes, and the topic names are the node's parameter defaults.

And each loads in the tool it is for, by that tool's own rules (each test names the file and version it
follows; the tools themselves are not installable here, so their rules are restated in Python):

- Foxglove / Lichtblick: the layout import's validation (Lichtblick 1.28.1 validateLayoutData), the title key
  each reads, the panel configs' required keys, and every message path in their message-path grammar;
- PlotJuggler (3.17, plotjuggler-ros-plugins 2.3.1): every curve present after loading, in both orders the
  docs give (the layout first with its ROS 2 streamer, or the data first)."""

from __future__ import annotations

import importlib
import json
import re
from pathlib import Path
from xml.etree import ElementTree

import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from flutter_ros.fin.simulation import FinSample
from flutter_ros.ros import layouts, topics
from flutter_ros.ros.messages import StateEncoder
from flutter_ros.ros.parameters import all_parameter_defaults

LAYOUTS = Path(__file__).resolve().parents[2] / "layouts"
BY_NAME = {t.name: t for t in topics.TOPICS.values()}


def _message(topic: topics.Topic):
    package, namespace, name = topic.type.split("/")
    return getattr(importlib.import_module(f"{package}.{namespace}"), name)()


def _resolve(topic: topics.Topic, path: str) -> None:
    """Raise unless ``path`` (``a.b.c`` or ``position[i]``) is a field of the topic's message."""
    value = _message(topic)
    for part in path.split("."):
        match = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", part)
        value = getattr(value, match.group(1))
        if match.group(2) is not None:
            assert int(match.group(2)) < len(topics.JOINT_NAMES), path


def test_committed_layouts_are_the_generated_ones(tmp_path: Path) -> None:
    layouts.main([str(tmp_path)])
    for name in (layouts.FOXGLOVE_FILE, layouts.PLOTJUGGLER_FILE):
        assert (LAYOUTS / name).read_text() == (tmp_path / name).read_text(), f"regenerate {name}"


def _foxglove_paths() -> list[str]:
    config = json.loads((LAYOUTS / layouts.FOXGLOVE_FILE).read_text())["configById"]
    paths = [p["value"] for panel in config.values() for p in panel.get("paths", [])]
    return paths + [panel["xAxisPath"]["value"] for panel in config.values() if "xAxisPath" in panel]


def test_foxglove_paths_are_fields_the_node_publishes() -> None:
    paths = _foxglove_paths()
    assert len(paths) == 8
    for path in paths:
        topic_name, field = path.split(".", 1)
        topic = BY_NAME[topic_name]
        assert topic.direction == "out", path
        _resolve(topic, field)


def test_plotjuggler_series_are_fields_the_node_publishes() -> None:
    root = ElementTree.parse(LAYOUTS / layouts.PLOTJUGGLER_FILE).getroot()
    names = [n for c in root.iter("curve") for n in (c.get("curve_x"), c.get("curve_y")) if n]
    names += [c.get("name") for c in root.iter("curve") if c.get("curve_x") is None]
    assert len(names) == 8
    for name in names:
        topic = next(t for n, t in BY_NAME.items() if name.startswith(n + "/"))
        rest = name[len(topic.name) + 1:].split("/")
        if topic is topics.JOINT_STATES:  # PlotJuggler: /topic/<joint>/<array>
            assert rest[0] in topics.JOINT_NAMES and f"{rest[1]}[{rest[0]}]" in topic.fields, name
        else:
            _resolve(topic, ".".join(rest))
            assert ".".join(rest) in topic.fields, name


def test_joint_indices_are_the_encoders_order() -> None:
    sample = FinSample(*([0] * len(FinSample._fields)))
    msg = deserialize_message(StateEncoder().joint_state(sample), JointState)
    assert tuple(msg.name) == topics.JOINT_NAMES
    assert topics.ACTUATED_JOINT in topics.JOINT_NAMES


@pytest.mark.parametrize("topic", [t for t in topics.TOPICS.values() if t.parameter], ids=lambda t: t.parameter)
def test_topic_names_are_the_node_parameter_defaults(topic: topics.Topic) -> None:
    assert all_parameter_defaults()[topic.parameter] == topic.name
    _message(topic)  # the type exists


# ---- Foxglove and Lichtblick: the layout import ----
def _foxglove() -> dict:
    return json.loads((LAYOUTS / layouts.FOXGLOVE_FILE).read_text())


def _lichtblick_validate_layout_data(data: object) -> list[str]:
    """The errors of Lichtblick 1.28.1's validateLayoutData (packages/suite-base/src/util/layout.ts), which its
    layout import (hooks/useLayoutTransfer.tsx) runs before accepting a file."""
    if not isinstance(data, dict):
        return ["expected an object"]
    errors = []
    missing = [f for f in ("configById", "globalVariables") if not isinstance(data.get(f), dict)]
    playback = data.get("playbackConfig")
    if not isinstance(playback, dict) or not isinstance(playback.get("speed"), (int, float)) \
            or isinstance(playback.get("speed"), bool):
        missing.append("playbackConfig")
    if missing:
        errors.append(f'missing or invalid "{missing[0]}"' if len(missing) == 1 else
                      "missing or invalid fields: " + ", ".join(f'"{f}"' for f in missing))
    if "userNodes" in data and not isinstance(data["userNodes"], dict):
        errors.append('invalid "userNodes"')
    if data.get("layout") is not None and not isinstance(data["layout"], (str, dict)):
        errors.append('invalid "layout"')
    if data.get("version") is not None and not isinstance(data["version"], (int, float)):
        errors.append('invalid "version"')
    return errors


def test_lichtblick_validation_is_restated_faithfully() -> None:
    # the cases of Lichtblick 1.28.1's own util/layout.test.ts ("validateLayoutData")
    assert _lichtblick_validate_layout_data([]) == ["expected an object"]
    assert _lichtblick_validate_layout_data({"configById": {}, "globalVariables": {}}) == \
        ['missing or invalid "playbackConfig"']
    assert _lichtblick_validate_layout_data(
        {"configById": {}, "globalVariables": {}, "playbackConfig": {"speed": 1}, "userNodes": []}) == \
        ['invalid "userNodes"']


def test_foxglove_layout_passes_the_layout_import() -> None:
    data = _foxglove()
    assert _lichtblick_validate_layout_data(data) == []
    # Foxglove (@foxglove/studio-base 1.48, PlaybackSpeedControls.tsx) reads playbackConfig.speed unguarded
    assert data["playbackConfig"]["speed"] > 0


def _mosaic_leaves(node: object) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert isinstance(node, dict) and node["direction"] in ("row", "column"), node
    return _mosaic_leaves(node["first"]) + _mosaic_leaves(node["second"])


def test_foxglove_panels_are_laid_out_and_titled_where_the_apps_read_titles() -> None:
    data = _foxglove()
    config = data["configById"]
    assert sorted(_mosaic_leaves(data["layout"])) == sorted(config)  # react-mosaic: each panel once
    for panel_id, panel in config.items():
        assert panel_id.split("!")[0] in ("Plot", "3D"), panel_id  # getPanelTypeFromId: the type before "!"
        # Foxglove: PANEL_TITLE_CONFIG_KEY = "foxglovePanelTitle" (@foxglove/studio-base 1.48 util/layout.ts);
        # Lichtblick 1.28.1: "lichtblickPanelTitle" (suite-base util/layout.ts); a "title" key is read by neither
        assert panel["foxglovePanelTitle"] == panel["lichtblickPanelTitle"] != ""
        assert "title" not in panel
    titles = [p["foxglovePanelTitle"] for p in config.values()]
    assert titles == [panel[0] for panel in layouts.PANELS] + [layouts.THREE_D_TITLE]


#: Lichtblick 1.28.1 panels/Plot/utils/config.ts: PlotConfig's keys that are not optional, and PlotPath's.
_PLOT_KEYS = {"paths", "showLegend", "legendDisplay", "showPlotValuesInLegend", "showXAxisLabels", "showYAxisLabels",
              "isSynced", "xAxisVal", "sidebarDimension"}
#: Lichtblick 1.28.1 panels/ThreeDeeRender/IRenderer.ts RendererConfig, camera.ts CameraState.
_RENDERER_KEYS = {"cameraState", "followTf", "followMode", "scene", "publish", "transforms", "topics", "layers",
                  "imageMode"}
_CAMERA_KEYS = {"distance", "perspective", "phi", "target", "targetOffset", "targetOrientation", "thetaOffset", "fovy",
                "near", "far"}


def test_foxglove_panel_configs_have_the_keys_their_panels_declare() -> None:
    from flutter_ros.ros.markers import FRAME

    for panel_id, panel in _foxglove()["configById"].items():
        if panel_id.startswith("Plot!"):
            assert _PLOT_KEYS <= set(panel), _PLOT_KEYS - set(panel)
            assert panel["xAxisVal"] in ("timestamp", "index", "custom", "currentCustom")
            assert panel["legendDisplay"] in ("floating", "top", "left", "none")
            for path in panel["paths"]:
                assert isinstance(path["value"], str) and isinstance(path["enabled"], bool)
                assert path["timestampMethod"] in ("receiveTime", "headerStamp")  # util/time.ts TimestampMethod
        else:
            assert _RENDERER_KEYS <= set(panel) and _CAMERA_KEYS == set(panel["cameraState"])
            assert panel["followMode"] in ("follow-pose", "follow-position", "follow-none")
            assert panel["followTf"] == FRAME  # the markers' frame, the URDF's root
            assert set(panel["topics"]) == {topics.MARKERS.name, topics.ROBOT_DESCRIPTION.name}
            assert all(BY_NAME[t].direction == "out" for t in panel["topics"])
            assert all(layer["layerId"] == "foxglove.Grid" for layer in panel["layers"].values())


# ---- the message-path grammar of Foxglove and Lichtblick ----
class _MessagePathParser:
    """The grammar of Lichtblick 1.28.1 packages/message-path/src/grammar.ne (Foxglove Studio's, which it
    forked), restated as a recursive-descent parser: ``parse`` is the parsed path, or None where nearley finds
    no complete parse (parseMessagePath returns undefined).

    main -> topicName messagePath? modifier?; topicName -> slashID+ | id slashID* | quotedString;
    messagePath -> messagePathElement* "."?; messagePathElement -> "." name slice? filter? | filter;
    slice -> "[" sliceVal "]" | "[" sliceVal? ":" sliceVal? "]"; filter -> "{" simplePath? (op value)? "}";
    modifier -> ".@" id?
    """

    _ID = re.compile(r"[a-zA-Z0-9_-]+")
    _INTEGER = re.compile(r"-?[0-9]+")
    _VARIABLE = re.compile(r"\$(?:[a-zA-Z0-9_-]+)?")
    _OPERATORS = ("==", "!=", ">=", "<=", ">", "<")

    def __init__(self, text: str) -> None:
        self.text, self.at = text, 0

    @classmethod
    def parse(cls, text: str) -> dict | None:
        parser = cls(text)
        try:
            result = parser._main()
        except SyntaxError:
            return None
        return result if parser.at == len(text) else None

    def _peek(self, token: str) -> bool:
        return self.text.startswith(token, self.at)

    def _take(self, token: str) -> bool:
        if self._peek(token):
            self.at += len(token)
            return True
        return False

    def _match(self, pattern: re.Pattern) -> str | None:
        found = pattern.match(self.text, self.at)
        if found is None:
            return None
        self.at = found.end()
        return found.group(0)

    def _quoted(self) -> str:
        if not self._take('"'):
            raise SyntaxError("quote")
        out = []
        while not self._take('"'):
            if self.at >= len(self.text):
                raise SyntaxError("unterminated")
            if self._take('\\\\') or self._take('\\"'):
                out.append(self.text[self.at - 1])
            else:
                out.append(self.text[self.at])
                self.at += 1
        return "".join(out)

    def _main(self) -> dict:
        topic = self._topic()
        parts: list[dict] = []
        modifier = None
        while self.at < len(self.text):
            if self._peek(".@"):
                self.at += 2
                modifier = self._match(self._ID) or ""
                break
            if self._take("."):
                if self.at == len(self.text):  # the trailing dot: an empty name (invalid, for autocomplete)
                    parts.append({"type": "name", "name": ""})
                    break
                name = self._quoted() if self._peek('"') else self._match(self._ID)
                if name is None:
                    raise SyntaxError("name")
                parts.append({"type": "name", "name": name})
                if self._peek("["):
                    parts.append(self._slice())
                if self._peek("{"):
                    parts.append(self._filter())
            elif self._peek("{"):
                parts.append(self._filter())
            else:
                raise SyntaxError(f"at {self.at}")
        return {"topic": topic, "parts": parts, "modifier": modifier}

    def _topic(self) -> str:
        if self._peek('"'):
            return self._quoted()
        start = self.at
        self._match(self._ID)
        while self._take("/"):
            self._match(self._ID)
        if self.at == start:
            raise SyntaxError("topic")
        return self.text[start:self.at]

    def _slice_value(self) -> int | str | None:
        value = self._match(self._VARIABLE)
        if value is not None:
            return value
        number = self._match(self._INTEGER)
        return int(number) if number is not None else None

    def _slice(self) -> dict:
        self._take("[")
        start = self._slice_value()
        if self._take("]"):
            if start is None:
                raise SyntaxError("empty index")
            return {"type": "slice", "start": start, "end": start}
        if not self._take(":"):
            raise SyntaxError("slice")
        end = self._slice_value()
        if not self._take("]"):
            raise SyntaxError("slice end")
        return {"type": "slice", "start": 0 if start is None else start, "end": end}

    def _filter(self) -> dict:
        self._take("{")
        path = []
        first = self._match(self._ID)
        if first is not None:
            path.append(first)
            while self._take("."):
                part = self._match(self._ID)
                if part is None:
                    raise SyntaxError("filter path")
                path.append(part)
        operator = next((op for op in self._OPERATORS if self._take(op)), None)
        if operator is not None:
            value = self._match(self._VARIABLE) or self._match(self._INTEGER)
            if value is None:
                for literal in ("true", "false"):
                    if self._take(literal):
                        value = literal
                if value is None and (self._peek("'") or self._peek('"')):
                    quote = self.text[self.at]
                    end = self.text.index(quote, self.at + 1)
                    self.at = end + 1
                    value = "string"
            if value is None:
                raise SyntaxError("filter value")
        if not self._take("}"):
            raise SyntaxError("filter end")
        return {"type": "filter", "path": path}


@pytest.mark.parametrize(("path", "parses"), [
    # Lichtblick 1.28.1 packages/message-path/src/parseMessagePath.test.ts
    ("/some0/nice_topic.with[99].stuff[0]", True), ("/some0/nice_topic.with[99].stuff[0].@derivative", True),
    ("some0/nice_topic.with[99].stuff[0]", True), ("some_nice_topic", True), ("/topic.foo[1:3].bar", True),
    ("/topic.foo[:].bar", True), ("/topic.foo[$a:$b].bar", True), ("/", True), ("/topic.", True),
    ("/topic.foo{}", True), ("/topic.foo{==-3}", True), ("blah", True), ("100", True), ("blah.blah", True),
    ("[100]", False), ("[-100]", False), ("/topic.no.2d.arrays[0][1]", False), ("/topic.foo[].bar", False),
    ("/topic.foo[bar]", False), ("/topic.foo{bar==}", False), ("/topic.foo{bar==baz}", False),
])
def test_the_grammar_restated_agrees_with_its_own_tests(path: str, parses: bool) -> None:
    assert (_MessagePathParser.parse(path) is not None) == parses


def test_foxglove_paths_parse_in_the_message_path_grammar() -> None:
    for path in _foxglove_paths():
        parsed = _MessagePathParser.parse(path)
        assert parsed is not None, path
        assert parsed["modifier"] is None and parsed["topic"] in BY_NAME, path
        names = [p["name"] for p in parsed["parts"] if p["type"] == "name"]
        assert names and all(names), f"{path}: an empty field name"
        # each parsed field, in order, with its index: the path the node's message type resolves
        rebuilt = "".join(f".{p['name']}" if p["type"] == "name" else f"[{p['start']}]" for p in parsed["parts"])
        assert f"{parsed['topic']}{rebuilt}" == path
        _resolve(BY_NAME[parsed["topic"]], rebuilt[1:])


# ---- PlotJuggler: the curves present after loading ----
def _plotjuggler() -> ElementTree.Element:
    return ElementTree.parse(LAYOUTS / layouts.PLOTJUGGLER_FILE).getroot()


def _restored(root: ElementTree.Element, series: set[str]) -> list[str]:
    """The curves PlotWidget::xmlLoadState (PlotJuggler 3.17, plotjuggler_app/plotwidget.cpp) restores when
    ``series`` exist: a time-series curve whose name is a series, an XY curve whose curve_x and curve_y both
    are; the others are dropped ("Can't find one or more curves")."""
    kept = []
    for curve in root.iter("curve"):
        if curve.get("curve_x") is not None:
            if curve.get("curve_x") in series and curve.get("curve_y") in series:
                kept.append(curve.get("name"))
        elif curve.get("name") in series:
            kept.append(curve.get("name"))
    return kept


def test_plotjuggler_layout_first_starts_its_streamer_with_every_curve_kept() -> None:
    """docs/node.md's live order: load the layout, answer "Start the previously used streaming plugin?" with
    Yes. PlotJuggler 3.17 (mainwindow.cpp loadLayoutFromFile) then makes a placeholder series for the ``name``
    of every <curve> (readAllCurvesFromXML) before restoring the plots, and starts the named streamer, whose
    state is the <Plugins> entry of the same ID (loadPluginState → RosParserConfig::xmlLoadState)."""
    root = _plotjuggler()
    assert root.find("previouslyLoaded_Streamer").get("name") == layouts.PLOTJUGGLER_STREAMER == "ROS2 Topic Subscriber"
    placeholders = {c.get("name") for c in root.iter("curve")}
    assert _restored(root, placeholders) == [c.get("name") for c in root.iter("curve")]
    (plugin,) = root.find("Plugins").findall("plugin")  # loadPluginState: <plugin ID="...">
    assert plugin.get("ID") == layouts.PLOTJUGGLER_STREAMER
    assert plugin.find("use_header_stamp").get("value") == "true"  # the sim time of each state, as in Foxglove
    selected = plugin.find("selected_topics").get("value").split(";")
    needed = {t.name for n in layouts.plotjuggler_curves() for t in topics.TOPICS.values()
              if n.startswith(t.name + "/")}
    assert set(selected) == needed


def test_plotjuggler_data_first_keeps_every_curve() -> None:
    """docs/node.md's bag order: load the data, then the layout. The series are then those PlotJuggler's ROS 2
    parser makes of the fin's messages (JointState by joint name: /topic/<joint>/<array>)."""
    root = _plotjuggler()
    series = {layouts.plotjuggler_path(t, f) for t in topics.TOPICS.values() if t.direction == "out" for f in t.fields}
    assert _restored(root, series) == [c.get("name") for c in root.iter("curve")]
    assert set(layouts.plotjuggler_curves()) <= series
