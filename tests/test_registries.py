"""The registries of controllers (controllers.toml's [<kind>] tables) and scenes (scenes.toml): every command,
figure and builder reads the same lists, and a malformed entry is refused naming the file, table and key."""

from __future__ import annotations

import pytest
from conftest import ROOT

from auv_core.control import registry
from auv_core.reference import available_scenes


def test_every_registered_controller_has_its_core_fmu_slave_system_and_twin():
    from auv_cosim import plots, scenarios, systems
    from fmus.build import discover
    from fmus.build_c import c_twins

    known = registry.controllers()
    assert list(known) == ["dlismc", "pid", "dlpid"]
    slaves = {s.model_identifier for s in discover()}
    for kind, entry in known.items():
        assert entry.core_class.kind == kind
        assert entry.fmu in slaves and (ROOT / "systems" / f"{kind}.ssd").is_file()
        assert (f"{entry.fmu}C" in c_twins()) == entry.c_twin
        assert plots.STYLE[entry.label] == entry.color
    assert scenarios.CONTROLLERS == {k: e.label for k, e in known.items()}
    assert systems.CONTROLLER_FMUS == {k: e.fmu_file for k, e in known.items()}
    assert scenarios.SCENES == tuple(available_scenes()) == scenarios.PAPER_SCENES == (1, 2)
    assert plots.FIRST_FIGURE == {1: 7, 2: 14} and scenarios.first_figure(9) == 1


@pytest.mark.parametrize(("table", "message"), [
    ({"label": "X", "core": "X"}, r"controllers.toml \[x\]: no fmu"),
    ({"label": "X", "core": "X", "fmu": "XController", "colour": "red"}, r"\[x\]: unknown key 'colour'"),
    ({"label": "X", "core": "X", "fmu": "XController", "c_twin": "yes"}, r"\[x\]: c_twin = 'yes' is not a bool"),
])  # fmt: skip
def test_a_malformed_registry_entry_is_refused_naming_the_table_and_key(monkeypatch, table, message):
    monkeypatch.setattr(registry, "load_toml", lambda name: {"x": {**table, "paper": {"Kp_x": 1.0}}})
    registry.controllers.cache_clear()
    try:
        with pytest.raises(KeyError, match=message):
            registry.controllers()
    finally:
        monkeypatch.undo()
        registry.controllers.cache_clear()
    assert "dlismc" in registry.controllers()


def test_an_unknown_kind_names_the_known_ones():
    with pytest.raises(KeyError, match=r"no controller kind 'ctpd' in controllers.toml \(have: dlismc, pid, dlpid\)"):
        registry.controller("ctpd")
