"""The model registry: entry points, aliases, "did you mean", lazy import, clear load errors."""

from __future__ import annotations

import sys

import pytest
from click.testing import CliRunner

from hint_eval.cli import cli
from hint_eval.errors import ModelCheckError, ModelLoadError, UnknownModelError
from hint_eval.models.checks import CheckResult, model_to_check, require_passed
from hint_eval.models.registry import available, canonical_name, create, model_class, register, unregister
from tests.stubs import UniformModel, registered

BASELINES = ["fusion", "geo", "hgb", "lstm", "simlpe", "stgcnn", "trans"]


def test_the_seven_baselines_are_registered_through_entry_points():
    assert set(BASELINES) <= set(available())
    assert available()["trans"] == "baselines.trans:TransModel"


def test_every_entry_point_of_pyproject_is_registered():
    """The installed metadata lists pyproject.toml's models, so the conformance checks run over every one of them.

    An editable install keeps the entry points of when it was installed: a model added since needs a reinstall.
    """
    import tomllib
    from pathlib import Path

    declared = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())["project"]["entry-points"]
    missing = {k: v for k, v in declared["hint_bench.models"].items() if available().get(k) != v}
    assert not missing, f"declared in pyproject.toml but not installed: {missing}; reinstall with pip install -e ."


@pytest.mark.parametrize(("alias", "name"), [("tran", "trans"), ("stg", "stgcnn"), ("mlp", "simlpe"),
                                             ("fuse", "fusion"), ("geo", "geo")])
def test_paper_aliases(alias, name):
    assert canonical_name(alias) == name
    assert model_class(alias).name == name


def test_unknown_model_says_did_you_mean_and_lists_the_known_ones():
    with pytest.raises(UnknownModelError) as err:
        canonical_name("lstn")
    text = str(err.value)
    assert "Did you mean 'lstm'?" in text
    for name in BASELINES:
        assert name in text
    assert "docs/adding-a-model.md" in text


def test_listing_models_imports_no_plugin():
    for mod in [m for m in sys.modules if m.startswith("baselines.simlpe")]:
        del sys.modules[mod]
    available()
    canonical_name("mlp")
    assert "baselines.simlpe" not in sys.modules


def test_a_broken_entry_point_gives_a_load_error_not_a_traceback():
    register("broken", "no_such_module_xyz:Thing")
    try:
        with pytest.raises(ModelLoadError, match="cannot be imported"):
            model_class("broken")
    finally:
        unregister("broken")


def test_a_class_that_breaks_the_interface_is_refused():
    class NotAModel:
        name = "x"

    register("notamodel", NotAModel)
    try:
        with pytest.raises(ModelLoadError, match=r"subclass hint_eval\.api\.Model"):
            model_class("notamodel")
    finally:
        unregister("notamodel")


def test_missing_weights_name_the_fix(tmp_path):
    with pytest.raises(ModelLoadError) as err:
        create("lstm", weights=tmp_path / "nowhere")
    assert "hint-eval train --models lstm" in str(err.value)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ModelLoadError, match=r"model\.pt is missing"):
        create("trans", weights=tmp_path / "empty")


def test_corrupt_weights_are_refused(tmp_path):
    folder = tmp_path / "w"
    folder.mkdir()
    (folder / "model.pt").write_bytes(b"not a torch file")
    with pytest.raises(ModelLoadError, match="not a readable trans weights file"):
        create("trans", weights=folder)


def test_weights_of_another_model_are_refused(tmp_path):
    from baselines.lstm import LSTMModel

    LSTMModel().save(tmp_path / "lstm")
    with pytest.raises(ModelLoadError, match="expected format 1 of 'trans'"):
        create("trans", weights=tmp_path / "lstm")


def test_registered_class_is_usable():
    class Constant(UniformModel):
        name = "constant"

    with registered(Constant):
        assert "constant" in available()
        assert isinstance(create("constant"), Constant)
    assert "constant" not in available()


class _ShippedButBroken(UniformModel):
    name = "shippedbroken"

    @classmethod
    def pretrained(cls, version=None):
        raise ModelLoadError("weights file is corrupt")


def test_model_to_check_takes_given_weights_else_shipped_ones_else_a_quick_fit(tmp_path):
    shipped = model_to_check("geo")
    assert shipped.model is not None and shipped.note is None
    assert model_to_check("geo", fresh=True).model is None
    shipped.model.save(tmp_path / "geo")
    given = model_to_check("geo", weights=tmp_path / "geo", fresh=True)
    assert isinstance(given.model, shipped.cls) and given.model is not shipped.model
    with registered(_ShippedButBroken):
        broken = model_to_check("shippedbroken")
    assert broken.model is None and broken.note == "no usable shipped weights (weights file is corrupt)"


def test_require_passed_names_the_failed_checks():
    cls = model_class("geo")
    require_passed(cls, [CheckResult("check_a", True, "ok", 0.0)])
    with pytest.raises(ModelCheckError, match=r"model 'geo' failed 1 of 2 checks: check_b\."):
        require_passed(cls, [CheckResult("check_a", True, "ok", 0.0), CheckResult("check_b", False, "bad", 0.0)])


def test_cli_check_model_unknown_name_exits_1_with_suggestion(monkeypatch, capsys):
    from hint_eval.cli import main

    result = CliRunner().invoke(cli, ["check-model", "simple"], standalone_mode=False, catch_exceptions=True)
    assert isinstance(result.exception, UnknownModelError)
    monkeypatch.setattr(sys, "argv", ["hint-eval", "check-model", "simple"])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 1
    assert "Did you mean 'simlpe'?" in capsys.readouterr().err


def test_cli_main_reports_unknown_model_without_traceback(monkeypatch, capsys):
    from hint_eval.cli import main

    monkeypatch.setattr(sys, "argv", ["hint-eval", "check-model", "geoo"])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 1
    err = capsys.readouterr().err
    assert "Did you mean 'geo'?" in err and "Traceback" not in err


def test_cli_run_usage_error_exits_2(monkeypatch, capsys):
    from hint_eval.cli import main

    monkeypatch.setattr(sys, "argv", ["hint-eval", "run", "--models", "geo", "--latency-runs", "0"])
    with pytest.raises(SystemExit) as exit_info:
        main()
    assert exit_info.value.code == 2
