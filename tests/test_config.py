"""Bad input: one clear error naming the key, file or value; non-zero exit; no output left."""
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import sphjax
from sphjax.cli import main
from sphjax.config import ConfigError, apply_overrides

from conftest import dam_break_dict


def _write(tmp_path, raw):
    p = tmp_path / "scene.yaml"
    p.write_text(yaml.safe_dump(raw))
    return p


BAD = {
    "unknown_key": (lambda r: r["solver"].update(dt_facter=0.2), r"solver\.dt_facter: unknown key"),
    "nested_unknown_key": (lambda r: r["fluid"][0]["region"].update(centre=[0, 0]), r"fluid\.0\.region\.centre: unknown key"),
    "negative_dx": (lambda r: r["particles"].update(spacing=-0.01), r"particles\.spacing: Input should be greater than 0"),
    "wrong_type": (lambda r: r["solver"].update(t_end="long"), r"solver\.t_end: Input should be a valid number"),
    "fluid_outside": (lambda r: r["fluid"][0]["region"].update(upper=[0.5, 0.1143]), r"fluid\.0\.region: .*outside the domain"),
    "unknown_effect": (lambda r: r["effects"].append("surface_tension"), r"unknown effect 'surface_tension'"),
    "dt_above_cfl": (lambda r: r["solver"].update(dt=1e-3), r"solver\.dt = 0\.001 s exceeds the CFL stability limit"),
    "dim_mismatch": (lambda r: r.update(gravity=[0, 0, -9.81]), r"gravity has 3 components but dim is 2"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_clear_error_and_leaves_nothing(case, tmp_path, capsys):
    mutate, pattern = BAD[case]
    raw = dam_break_dict()
    mutate(raw)
    cfg = _write(tmp_path, raw)
    out = tmp_path / "run"
    code = main(["run", str(cfg), "--out", str(out), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error:")
    import re
    assert re.search(pattern, err), err
    assert not out.exists()
    assert not any(p.name.startswith(".run") for p in tmp_path.iterdir())
    with pytest.raises(ConfigError):
        sphjax.load_scene(cfg)


def test_missing_file_named(tmp_path):
    with pytest.raises(ConfigError, match="nope.yaml"):
        sphjax.load_config(tmp_path / "nope.yaml")


def test_existing_run_directory_is_not_overwritten(tmp_path, capsys):
    cfg = _write(tmp_path, dam_break_dict())
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    assert main(["run", str(cfg), "--out", str(out), "--no-progress"]) == 2
    assert "already exists" in capsys.readouterr().err
    assert (out / "keep.txt").read_text() == "precious"


def test_overrides_are_typed_and_nested():
    raw = apply_overrides(dam_break_dict(), ["solver.dt_factor=0.2", "fluid.0.lattice=hex", "eos.type=linear"])
    conf = sphjax.parse_config(raw)
    assert conf.solver.dt_factor == 0.2 and conf.fluid[0].lattice == "hex" and conf.eos.type == "linear"
    with pytest.raises(ConfigError, match="key.path=value"):
        apply_overrides(raw, ["solver.dt_factor"])


def test_checkpoint_policy_spellings():
    """solver.checkpoint true / false are the policies nested / none; others are refused by name."""
    for given, policy in (("true", "nested"), ("false", "none"), ("steps", "steps"), ("none", "none")):
        conf = sphjax.parse_config(apply_overrides(dam_break_dict(), [f"solver.checkpoint={given}"]))
        assert conf.solver.checkpoint == policy
    assert sphjax.parse_config(dam_break_dict()).solver.checkpoint == "nested"
    with pytest.raises(ConfigError, match=r"solver\.checkpoint"):
        sphjax.parse_config(apply_overrides(dam_break_dict(), ["solver.checkpoint=every"]))


def test_console_script_exit_code(tmp_path):
    raw = dam_break_dict()
    raw["effects"].append("magic")
    cfg = _write(tmp_path, raw)
    proc = subprocess.run([sys.executable, "-m", "sphjax.cli", "run", str(cfg), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "unknown effect 'magic'" in proc.stderr
    assert not (tmp_path / "o").exists()


def test_the_config_reference_is_generated_from_the_current_models():
    """docs/config.md is ``python -m sphjax.config.reference`` of the code as it is."""
    from sphjax.config.reference import render
    doc = Path(__file__).resolve().parents[1] / "docs" / "config.md"
    assert doc.read_text() == render(), "regenerate it: python -m sphjax.config.reference > docs/config.md"


def test_bundled_configs_load_by_name_and_all_validate():
    """Every bundled config is addressable by name and is a valid scene or design study
    (whose scene is bundled too)."""
    from sphjax.config import config_path, read_yaml
    from sphjax.data import bundled_configs, is_study
    from sphjax.design.config import DesignConfig
    configs = bundled_configs()
    assert {"dam_break_2d", "tsunami_coast_3d", "breakwater_design_2d"} <= set(configs)
    for name, path in configs.items():
        assert config_path(name) == path
        if is_study(path):
            study = DesignConfig.model_validate(read_yaml(path))
            assert sphjax.load_config(Path(study.scene).stem, study.set).name
        else:
            assert sphjax.load_config(name).name
    with pytest.raises(sphjax.ConfigError, match="no bundled config has that name"):
        sphjax.load_config("dam_brake_2d")
