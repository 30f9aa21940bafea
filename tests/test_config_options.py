"""`--set FIELD=VALUE`: any ChainEnvConfig field on the main job, sweep, compare and training, typed and helped by
the config's own metadata, and recorded in the stored trial key (issue 14)."""

import argparse
import dataclasses
import json

import pytest

import chainenv
from evaluation.cli import main as evaluation_main
from evaluation.store import Store
from conftest import NO_OUTPUTS
from policies import run as main_job
from policies.config_options import fields_help, parse_override



@pytest.mark.parametrize("text, expected", [
    ("ir_count=8", ("ir_count", 8)),
    ("max_speed=0.25", ("max_speed", 0.25)),
    ("reward=shaped", ("reward", "shaped")),
    ("prey_distance=none", ("prey_distance", None)),
    ("prey_distance=1.2", ("prey_distance", 1.2)),
])
def test_a_value_gets_its_fields_type(text, expected):
    name, value = parse_override(text)
    assert (name, value) == expected and type(value) is type(expected[1])


@pytest.mark.parametrize("text, words", [
    ("ir_count=1.5", ["'ir_count'", "'1.5'", "int"]),
    ("max_sped=0.3", ["unknown config field 'max_sped'", "did you mean 'max_speed'"]),
    ("max_speed", ["not FIELD=VALUE"]),
    ("=3", ["not FIELD=VALUE"]),
    ("arena_size=big", ["'arena_size'", "float"]),
])
def test_a_bad_name_or_value_is_refused_by_name(text, words):
    with pytest.raises(argparse.ArgumentTypeError) as error:
        parse_override(text)
    assert all(w in str(error.value) for w in words), str(error.value)


def test_the_help_lists_every_field_with_its_own_help_text(capsys):
    text = fields_help()
    for f in dataclasses.fields(chainenv.ChainEnvConfig):
        assert f"  {f.name} (" in text and f.metadata["help"] in text
    with pytest.raises(SystemExit):
        main_job.parse_args(["--help"])
    assert text in capsys.readouterr().out  # the main job's --help shows the list as written


def test_the_main_job_refuses_a_field_its_own_options_set(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main_job.parse_args([*NO_OUTPUTS, "--set", "n_robots=3"])
    assert exit_info.value.code == 2 and "n_robots is set by --robots" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main_job.parse_args([*NO_OUTPUTS, "--set", "ir_count=8", "--set", "ir_count=9"])
    assert "given twice" in capsys.readouterr().err
    assert main_job.parse_args([*NO_OUTPUTS, "--set", "ir_count=8"]).overrides == {"ir_count": 8}


def test_a_sweep_records_its_overrides_in_the_key_beside_the_defaults(tmp_path, capsys):
    db = tmp_path / "r.db"
    base = ["sweep", "--policies", "random", "--setups", "3x0.6", "--seeds", "0", "--time-limit", "1", "--db", str(db),
            "--workers", "1", "--no-progress"]
    assert evaluation_main(base) == 0
    assert evaluation_main([*base, "--set", "ir_count=8", "--set", "max_speed=0.25"]) == 0
    assert evaluation_main([*base, "--set", "max_speed=0.25", "--set", "ir_count=8"]) == 0  # same key: skipped
    assert "1 already stored" in capsys.readouterr().out
    with Store(db) as store:
        rows = store.trials()
    assert sorted(r["config"] for r in rows) == ['{"ir_count": 8, "max_speed": 0.25}', "{}"]
    assert len({r["key"] for r in rows}) == 2
    # a value the env refuses stops the sweep before any row
    assert evaluation_main([*base, "--set", "ir_count=0"]) == 2
    assert "ir_count" in capsys.readouterr().err


def test_a_preset_takes_the_overrides_too(tmp_path):
    db = tmp_path / "r.db"
    assert evaluation_main(["sweep", "--preset", "quick", "--trials", "1", "--time-limit", "0.12", "--db", str(db),
                            "--workers", "1", "--no-progress", "--set", "ir_noise=0"]) == 0
    with Store(db) as store:
        configs = {r["config"] for r in store.trials()}
    assert configs == {'{"ir_noise": 0.0}'}


def test_compare_runs_and_labels_its_trials_with_the_overrides(tmp_path):
    pytest.importorskip("matplotlib", reason="compare draws with matplotlib (the eval extra)")
    out = tmp_path / "cmp"
    assert evaluation_main(["compare", "--policies", "random", "--setups", "3x0.6", "--seeds", "0-1", "--time-limit",
                            "1", "--out", str(out), "--workers", "1", "--no-progress", "--set", "ir_count=8"]) == 0
    assert 'Config overrides: {"ir_count": 8}' in (out / "compare.md").read_text()
    with Store(out / "compare.db") as store:
        assert {r["config"] for r in store.trials()} == {'{"ir_count": 8}'}


def test_training_takes_the_overrides_into_its_envs_and_its_record():
    pytest.importorskip("stable_baselines3", reason="training needs the train extra")
    from training import train_ppo
    cfg = train_ppo.parse_args(["--set", "ir_count=8", "--robots", "3", "--out", "runs/never_written"])
    assert cfg.env_overrides == {"ir_count": 8}
    env = train_ppo.env_factory(cfg, 0.6)()
    assert env.config.ir_count == 8 and env.layout.ir_count == 8
    assert json.loads(json.dumps(train_ppo._jsonable(cfg)))["env_overrides"] == {"ir_count": 8}
    with pytest.raises(SystemExit):
        train_ppo.parse_args(["--set", "reward=shaped"])  # --reward owns it
