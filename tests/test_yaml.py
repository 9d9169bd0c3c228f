"""Typed YAML loading: one error naming the file, the key and what was expected."""

import typing
from dataclasses import dataclass, field

import pytest
from pydrake.multibody.plant import MultibodyPlantConfig

from drake_hds._yaml import apply_overrides, load_typed
from drake_hds.errors import InputError


@dataclass
class Item:
    time: float = 0.0
    kind: str = "push"


@dataclass
class Leaf:
    gain: float = 1.0


@dataclass
class Other:
    count: int = 1


@dataclass
class Schema:
    name: str = ""
    duration: float = 6.0
    q: list[float] = field(default_factory=lambda: [0.0, 0.0])
    position: typing.Optional[list[float]] = None  # noqa: UP045
    plant_config: MultibodyPlantConfig = field(
        default_factory=lambda: MultibodyPlantConfig(time_step=1e-3)
    )
    items: list[Item] = field(default_factory=list)
    named: dict[str, Item] = field(default_factory=dict)
    choice: Leaf | Other = field(default_factory=Leaf)


def test_loads_layered_values_and_drake_structs(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(
        "duration: 3\nplant_config: {time_step: 2e-3}\nitems: [{time: 1.5}]\n"
        "named: {a: {kind: pull}}\nchoice: !Other {count: 4}\n"
    )
    s = load_typed(Schema, filename=path)
    assert s.duration == 3.0
    assert s.plant_config.time_step == 2e-3
    assert s.items == [Item(time=1.5)]
    assert s.named == {"a": Item(kind="pull")}
    assert s.choice == Other(count=4)
    defaults = Schema()
    load_typed(Schema, data="plant_config: {time_step: 0.01}", defaults=defaults)
    overrides = ["plant_config.time_step=5e-4", "q=[1, 2]", "position=[0.5, 0, 1]"]
    layered = apply_overrides(s, overrides)
    assert layered.plant_config.time_step == 5e-4
    assert layered.q == [1.0, 2.0] and layered.position == [0.5, 0.0, 1.0]
    # Neither the loaded object nor the defaults are changed.
    assert s.plant_config.time_step == 2e-3 and s.q == [0.0, 0.0]
    assert defaults.plant_config.time_step == 1e-3


@pytest.mark.parametrize(
    "text, message",
    [
        ("durationx: 1", "s.yaml: durationx: unknown key (expected one of ["),
        ("duration: abc", "s.yaml: duration: expected a number, got 'abc'"),
        ("duration: .nan", "s.yaml: duration: expected a number, got NaN"),
        ("q: [1, a]", "s.yaml: q[1]: expected a number, got 'a'"),
        ("q: 3", "s.yaml: q: expected a list, got 3"),
        ("plant_config: {time_step: x}", "s.yaml: plant_config.time_step: expected a number"),
        ("items: [{time: 1, foo: 2}]", "s.yaml: items[0].foo: unknown key"),
        ("named: {a: {time: []}}", "s.yaml: named.a.time: expected a number, got []"),
        ("choice: !Nope {}", "s.yaml: choice: expected one of the tags ['!Leaf', '!Other']"),
        ("choice: !Other {count: 1.5}", "s.yaml: choice.count: expected an integer, got 1.5"),
        ("name: [", "s.yaml: not valid YAML"),
    ],
)
def test_bad_file_names_the_key(tmp_path, text, message):
    path = tmp_path / "s.yaml"
    path.write_text(text + "\n")
    with pytest.raises(InputError) as info:
        load_typed(Schema, filename=path)
    assert str(info.value).startswith(str(tmp_path / message.split(":")[0]) + ":")
    assert message.split(": ", 1)[1] in str(info.value)


@pytest.mark.parametrize(
    "override, message",
    [
        ("foo=1", "--set foo=1: foo: unknown key"),
        ("duration", "--set 'duration': expected dotted.key=value"),
        ("plant_config.time_step=abc", "plant_config.time_step: expected a number, got 'abc'"),
    ],
)
def test_bad_override_names_the_key(override, message):
    with pytest.raises(InputError, match=message.replace("[", r"\[")):
        apply_overrides(Schema(), [override])


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="missing.yaml: cannot read the file"):
        load_typed(Schema, filename=tmp_path / "missing.yaml")
