"""Named settings (gddpg.presets): each equals the option string it names, is recorded in a run and kept on resume."""

import json

import numpy as np
import pytest

from gddpg.algorithms import ALGORITHMS, configure, get_algorithm, resume, start_or_resume
from gddpg.cli import main
from gddpg.experiments.sweep import parse_entry, plan, write_manifest
from gddpg.presets import DEFAULT_PRESET, PRESETS, get_preset
from gddpg.rl.checkpoint import load_checkpoint
from gddpg.rl.config import TrainConfig

GENTLE_STRING = (
    "guided-ddpg:noise_sigma=0.2:trajopt_l2=0:supervisor_state=no-wrench:supervisor_action_bound=0:q_method=quadratic"
)
DEMO_STRING = "guided-ddpg:noise_sigma=0.2:trajopt_noise=1.0:trajopt_l2=0:supervisor_action_bound=0:q_method=quadratic"
TINY = ["--hidden-sizes", "16x16", "--eval-every", "0", "--eval-episodes", "1", "--no-progress"]


def _config_of(entry):
    algo, overrides = parse_entry(entry)
    return get_algorithm(algo).config_cls().replace(**overrides)


@pytest.mark.parametrize(
    ("name", "entry", "env"),
    [("gentle", GENTLE_STRING, {"torque_scale": 0.01}), ("demo-cartesian", DEMO_STRING, {"action_mode": "cartesian"})],
)
def test_a_preset_is_the_option_string_it_names(name, entry, env):
    config, env_options = configure("guided-ddpg", name)
    assert config == _config_of(entry) and env_options == env
    assert configure("guided-ddpg", name, {"c": 10.0}, {"horizon": 30}) == (
        _config_of(entry + ":c=10"),
        {**env, "horizon": 30},
    )
    assert configure("ddpg", name) == (get_algorithm("ddpg").config_cls(), env)  # DDPG keeps its own defaults there


def test_paper_is_the_defaults_and_every_preset_validates():
    for algo, cls in ALGORITHMS.items():
        assert configure(algo, DEFAULT_PRESET) == (cls.config_cls(), {})
        for preset in PRESETS.values():
            configure(algo, preset.name)  # raises on a field the algorithm does not have
    assert DEFAULT_PRESET == TrainConfig().preset == "paper"
    for preset in PRESETS.values():
        assert set(preset.overrides) | set(preset.env_overrides) <= set(ALGORITHMS)  # no per-algorithm entry for a typo
        assert preset.description.endswith(".") and preset.source


def test_pendulum_preset_is_the_zoo_tuning():
    zoo = dict(
        hidden_sizes=(256, 256),
        gamma=0.98,
        tau=0.005,
        batch_size=256,
        actor_lr=1e-3,
        critic_lr=1e-3,
        learning_starts=1000,
    )
    cfg = {algo: configure(algo, "pendulum")[0] for algo in ("ddpg", "td3", "sac")}
    assert cfg["ddpg"] == get_algorithm("ddpg").config_cls(**zoo, noise="gaussian", noise_sigma=0.1)
    assert cfg["td3"] == get_algorithm("td3").config_cls(**zoo) and cfg["td3"].noise_sigma == 0.1
    assert cfg["sac"] == get_algorithm("sac").config_cls(**zoo, alpha_lr=1e-3)


def test_sweep_preset_equals_the_option_string_and_is_recorded(tmp_path):
    out = tmp_path / "sweep"
    (spec,) = plan(["guided-ddpg"], [0], "lego-2x2", 1, out, preset="gentle")
    (by_string,) = plan([GENTLE_STRING], [0], "lego-2x2", 1, tmp_path / "other", {"torque_scale": 0.01})
    assert spec.overrides == by_string.overrides and spec.env_options == by_string.env_options == {"torque_scale": 0.01}
    assert spec.train.preset == "gentle" and by_string.train.preset == DEFAULT_PRESET
    assert spec.run_dir == out / "guided-ddpg" / "seed0"
    (variant,) = plan(
        ["no-critic-guidance:c=10"], [0], "lego-2x2", 1, out, preset="gentle"
    )  # a variant's and the entry's over it
    assert variant.overrides == {**spec.overrides, "critic_guidance": False, "c": 10.0}
    assert write_manifest([spec], command="test")["preset"] == "gentle"
    assert json.loads((out / "sweep.json").read_text())["preset"] == "gentle"
    with pytest.raises(ValueError, match="preset 'gentle'"):
        write_manifest(plan(["guided-ddpg"], [0], "lego-2x2", 1, out, {"torque_scale": 0.01}), command="test")


def test_a_sweep_json_without_a_preset_continues_on_the_defaults(tmp_path):
    out = tmp_path / "sweep"
    specs = plan(["ddpg"], [0], "lego-2x2", 1, out)
    recorded = write_manifest(specs, command="test")
    del recorded["preset"]
    (out / "sweep.json").write_text(json.dumps(recorded))
    assert write_manifest(specs, command="again")["preset"] == DEFAULT_PRESET
    with pytest.raises(ValueError, match="preset 'paper'"):
        write_manifest(plan(["ddpg"], [0], "lego-2x2", 1, out, preset="pendulum"), command="test")


def test_train_records_the_preset_and_resume_keeps_it(tmp_path, capsys):
    out = tmp_path / "run"
    argv = [
        "train",
        "--algo",
        "td3",
        "--task",
        "Pendulum-v1",
        "--preset",
        "pendulum",
        "--rollouts",
        "1",
        "--out",
        str(out),
        *TINY,
    ]
    assert main(argv) == 0
    state = load_checkpoint(out)
    assert state["train_config"]["preset"] == "pendulum" and state["env_options"] == {}
    # the env bound filled in: Pendulum declares none
    assert state["config"] == {
        **configure("td3", "pendulum")[0].to_dict(),
        "hidden_sizes": (16, 16),
        "return_upper_bound": None,
    }
    assert main(["train", "--algo", "td3", "--out", str(out), "--resume", "--rollouts", "2", "--no-progress"]) == 0
    assert (
        load_checkpoint(out)["train_config"]["preset"] == "pendulum"
        and load_checkpoint(out)["counters"]["rollout"] == 2
    )
    assert (
        main(
            [
                "train",
                "--algo",
                "td3",
                "--out",
                str(out),
                "--resume",
                "--preset",
                "pendulum",
                "--rollouts",
                "3",
                "--no-progress",
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert (
        main(
            [
                "train",
                "--algo",
                "td3",
                "--out",
                str(out),
                "--resume",
                "--preset",
                "paper",
                "--rollouts",
                "4",
                "--no-progress",
            ]
        )
        == 2
    )
    assert "run of preset 'pendulum': it cannot resume under preset 'paper'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="run of preset 'pendulum': it cannot resume under preset 'paper'"):
        resume(out, TrainConfig(rollouts=4, progress=False))
    assert (
        main(
            [
                "train",
                "--algo",
                "td3",
                "--task",
                "Pendulum-v1",
                "--init-from",
                str(out),
                "--preset",
                "paper",
                "--rollouts",
                "1",
                "--out",
                str(tmp_path / "next"),
                *TINY,
            ]
        )
        == 2
    )
    assert "is a run of preset 'pendulum', whose config a new run starts from" in capsys.readouterr().err
    assert (
        main(
            [
                "train",
                "--algo",
                "td3",
                "--task",
                "Pendulum-v1",
                "--init-from",
                str(out),
                "--rollouts",
                "1",
                "--out",
                str(tmp_path / "next"),
                *TINY,
            ]
        )
        == 0
    )
    assert load_checkpoint(tmp_path / "next")["train_config"]["preset"] == "pendulum"


def test_a_preset_beneath_the_flags_and_env(tmp_path):
    out = tmp_path / "run"
    flags = [
        "--env",
        "torque_scale=0.02",
        "--env",
        "horizon=10",
        "--noise-sigma",
        "0.1",
        "--trajopt-samples",
        "2",
        "--n-ddpg",
        "1",
    ]
    assert (
        main(
            [
                "train",
                "--algo",
                "guided-ddpg",
                "--preset",
                "gentle",
                *flags,
                "--rollouts",
                "1",
                "--out",
                str(out),
                *TINY,
            ]
        )
        == 0
    )
    state = load_checkpoint(out)
    expected = configure(
        "guided-ddpg", "gentle", {"noise_sigma": 0.1, "hidden_sizes": (16, 16), "trajopt_samples": 2, "n_ddpg": 1}
    )[0]
    assert state["config"] == {**expected.to_dict(), "return_upper_bound": 0.0}  # the assembly env's bound, filled in
    assert state["env_options"] == {"torque_scale": 0.02, "horizon": 10}
    assert state["train_config"]["preset"] == "gentle"


def test_unknown_preset_exits_2_naming_the_choices(tmp_path, capsys):
    for command in (["train", "--algo", "ddpg"], ["sweep", "--algos", "ddpg", "--rollouts", "1"]):
        with pytest.raises(SystemExit) as e:
            main([*command, "--preset", "nope", "--out", str(tmp_path / "x")])
        assert e.value.code == 2
        err = capsys.readouterr().err
        assert "invalid choice: 'nope'" in err and all(name in err for name in PRESETS)
    with pytest.raises(
        ValueError, match="unknown preset 'nope'; presets are paper, gentle, demo-cartesian, robot, pendulum"
    ):
        get_preset("nope")


def test_train_help_names_the_presets(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "10000")  # one line per option: no wrapping at a preset name's hyphen
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--preset {paper,gentle,demo-cartesian,robot,pendulum}" in text
    assert all(" ".join(f"{p.name}: {p.description.rstrip('.')}".split()) in text for p in PRESETS.values())


class _Built(Exception):
    """Stops the demo where it has built its trainer's arguments."""


@pytest.mark.parametrize(
    ("mode", "preset", "options"),
    [
        (
            "cartesian",
            "demo-cartesian",
            {
                "noise_sigma": 0.2,
                "trajopt_noise": 1.0,
                "trajopt_l2": 0.0,
                "supervisor_action_bound": 0.0,
                "q_method": "quadratic",
            },
        ),
        ("torque", "paper", {}),
    ],
)
def test_demo_trains_in_its_preset(mode, preset, options, tmp_path, monkeypatch, capsys):
    import gddpg.algorithms
    from gddpg.guided import GuidedDDPGConfig

    built = {}

    def capture(algo, task, config, train, env_options, out_dir):
        built.update(algo=algo, config=config, train=train, env_options=env_options)
        raise _Built

    monkeypatch.setattr(gddpg.algorithms, "make_trainer", capture)
    assert (
        main(["demo", "--live", "off", "--action-mode", mode, "--rollouts", "1", "--out", str(tmp_path / "demo")]) != 0
    )  # stopped there
    assert built["config"] == GuidedDDPGConfig(**options) and built["train"].preset == preset
    assert built["env_options"] == {"action_mode": mode, "clearance": 1e-4}
    assert f"preset {preset}" in capsys.readouterr().out


ROBOT_ENV = {"action_mode": "cartesian", "clearance": 1e-4, "hole_estimate_noise": 2.5e-4}


def test_robot_preset_gives_each_learner_its_start_region():
    assert configure("ddpg", "robot")[1] == {**ROBOT_ENV, "start_radius": 1e-3}
    assert configure("guided-ddpg", "robot") == (_config_of(DEMO_STRING), {**ROBOT_ENV, "start_radius": 3e-3})
    assert configure("td3", "robot")[1] == ROBOT_ENV  # an algorithm it does not name: the env's 2 mm
    assert configure("ddpg", "robot", env_options={"start_radius": 2e-3})[1]["start_radius"] == 2e-3  # --env wins


def test_robot_preset_envs_start_within_their_radius_and_estimate_the_hole_with_its_noise():
    from gddpg import make_env

    for algo, radius in (("ddpg", 1e-3), ("guided-ddpg", 3e-3)):
        env = make_env("lego-2x2", **configure(algo, "robot")[1]).unwrapped
        starts, errors = [], []
        for seed in range(150):
            env.reset(seed=seed)
            starts.append(env.lateral_error())  # the hole sits at its nominal place: no hole_offset
            errors.append(env.hole_estimate[:2] - env.true_hole[:2])
        env.close()
        # the IK start is exact to well under a micrometre; a disc of radius r puts 19 % of starts beyond 0.9 r
        assert max(starts) <= radius + 1e-6 and sum(s > 0.9 * radius for s in starts) >= 10, (algo, max(starts))
        std = np.std(np.concatenate(errors))  # 300 draws: the std of a std estimate is 4 % of it
        assert abs(std - 2.5e-4) < 0.15 * 2.5e-4, std


def test_a_robot_sweep_starts_each_learner_in_its_region(tmp_path):
    specs = plan(["ddpg", "guided-ddpg"], [0], "lego-2x2", 1, tmp_path / "sweep", preset="robot")
    assert all(s.env_options == ROBOT_ENV for s in specs)  # sweep.json's env options: the common ones
    for spec, radius in zip(specs, (1e-3, 3e-3)):
        trainer = start_or_resume(spec.algo, spec.task, spec.overrides, spec.train, spec.env_options, spec.run_dir)
        assert trainer.env_options == {**ROBOT_ENV, "start_radius": radius}
