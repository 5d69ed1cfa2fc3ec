# ruff: noqa: E501
"""The bad-input table: one :class:`~benchmarks.bad_input.runner.Case` per row.

Rows: target (command module or env id), arguments, expected exit status (or env error class),
the regular expression of the error message, what is wrong. Exit status 2 is a rejected
argument, refused before any work; 1 a file whose contents a command rejects on the way (the
configuration files of the desk commands, checked against the robot). Arguments that are
refused come before any valid checkpoint in a row, so that no row loads a policy.
"""

from __future__ import annotations

from benchmarks.bad_input.runner import Case

CS = "benchmarks.compare_strategies"
EV = "scripts.evaluate"
RA = "scripts.run_assembly"
MT = "scripts.move_to"
SC = "scripts.store_configuration"
RD = "scripts.record_demonstration"
TD = "scripts.train_dmp"
OD = "scripts.optimise_dmp"
TR = "scripts.train"
PL = "scripts.plot_learning_curves"
RR = "benchmarks.readme_results"
CC = "scripts.calibrate_camera"
PE = "benchmarks.perception"
SA = "benchmarks.safety"
VE = "benchmarks.vec_env_throughput"
RO = "benchmarks.ray_overhead"
SY = "benchmarks.site_yaw"
GR = "benchmarks.grasp_reach"
RB = "benchmarks.robustness"
SS = "benchmarks.skill_steps"
LOW = "hybrid_env/IiwaBlockAssembly-v0"
OPT = "hybrid_env/IiwaBlockAssemblyOptions-v0"
JSON_BENCHMARKS = (
    "benchmarks.control",
    "benchmarks.dmp_peers",
    "benchmarks.env_throughput",
    "benchmarks.planning",
    "benchmarks.policy_search",
    "benchmarks.bad_input",
    "benchmarks.skill_steps",
)
"""The benchmarks whose only file argument is their ``--json`` output."""
OUT = ("--json", "{tmp}/out.json")
INT1 = r"expected an integer >= 1, got "
FOLDER = r"cannot write into the folder .*plain.txt is a file, not a folder"
READONLY = r"cannot write into the folder .*(Permission denied|Operation not permitted|Read-only file system)"
ZIP = r"is not a readable zip archive"
TRUNCATED_ZIP = (
    r"truncated.zip (is not a readable zip archive|lacks the members \['data', 'policy.pth'\])"
)
ADDRESS = r"expected HOST:PORT \(a host name or IP address, a port in \[1, 65535\]\), got "
CLOSED = "127.0.0.1:1"
"""A loopback port where no Ray cluster listens (the TCP probe is refused at once)."""
POSE = ("0.5", "0", "0.9", "0", "1", "0", "0")
Q = ("0", "0.5", "0", "-1.2", "0", "0.8", "0")

# fmt: off
CASES: list[Case] = [
    # ---------------------------------------------------------- benchmarks.compare_strategies
    Case(CS, (), 2, r"the following arguments are required: --json", "missing"),
    Case(CS, ("--json", "{dir}"), 2, r"argument --json: .* is a folder", "unwritable"),
    Case(CS, ("--json", "{file}/out.json"), 2, rf"argument --json: {FOLDER}", "unwritable"),
    Case(CS, ("--json", "{readonly}/o.json"), 2, rf"argument --json: {READONLY}", "unwritable"),
    Case(CS, ("--json", "{tmp}/out.txt"), 2, r"--json: .*out.txt is not a .json file", "malformed"),
    Case(CS, (*OUT, "--episodes", "0"), 2, rf"--episodes: {INT1}'0'", "out of range"),
    Case(CS, (*OUT, "--episodes", "two"), 2, rf"--episodes: {INT1}'two'", "malformed"),
    Case(CS, (*OUT, "--episodes", "2.5"), 2, rf"--episodes: {INT1}'2.5'", "malformed"),
    Case(CS, (*OUT, "--workers", "0"), 2, rf"--workers: {INT1}'0'", "out of range"),
    Case(CS, (*OUT, "--workers", "-3"), 2, rf"--workers: {INT1}'-3'", "out of range"),
    Case(CS, (*OUT, "--seeds", "-1"), 2, r"--seeds: expected an integer from 0 to", "out of range"),
    Case(CS, (*OUT, "--seeds", "1e3"), 2, r"--seeds: .* got '1e3'", "malformed"),
    Case(CS, (*OUT, "--seeds", str(2**40)), 2, r"--seeds: .* to 4294967294", "out of range"),
    Case(CS, (*OUT, "--robots", "ur5"), 2, r"--robots: unknown robot 'ur5'; accepted: iiwa14", "unknown"),
    Case(CS, (*OUT, "--robots", ","), 2, r"--robots: expected one or more .* robot names", "missing"),
    Case(CS, (*OUT, "--strategies", "magic"), 2, r"unknown strategy 'magic'; accepted: planning_only", "unknown"),
    Case(CS, (*OUT, "--perceptions", "lidar"), 2, r"unknown perception 'lidar'; accepted: exact", "unknown"),
    Case(CS, (*OUT, "--conditions", "x99"), 2, r"unknown condition 'x99'; accepted: none, x16", "unknown"),
    Case(CS, (*OUT, "--blocks", "0"), 2, r"--blocks: expected an integer from 1 to 4, got '0'", "out of range"),
    Case(CS, (*OUT, "--blocks", "5"), 2, r"--blocks: expected an integer from 1 to 4, got '5'", "out of range"),
    Case(CS, (*OUT, "--bias", "1,2"), 2, r"--bias: expected 3 comma-separated finite numbers X,Y,Z \(m\), got '1,2'", "malformed"),
    Case(CS, (*OUT, "--bias", "0,0,nan"), 2, r"--bias: expected 3 .* got '0,0,nan'", "out of range"),
    Case(CS, (*OUT, "--bias", "a,b,c"), 2, r"--bias: expected 3 .* got 'a,b,c'", "malformed"),
    Case(CS, (*OUT, "--noise", "-1"), 2, r"--noise: expected a finite number in \[0, 50\] \(mm\), got '-1'", "out of range"),
    Case(CS, (*OUT, "--noise", "nan"), 2, r"--noise: expected a finite number .* got 'nan'", "out of range"),
    Case(CS, (*OUT, "--noise", "5mm"), 2, r"--noise: expected a finite number .* got '5mm'", "malformed"),
    Case(CS, (*OUT, "--site-yaw", "200"), 2, r"--site-yaw: expected a finite number in \[-180, 180\] \(deg\), got '200'", "out of range"),
    Case(CS, (*OUT, "--site-yaw", "north"), 2, r"--site-yaw: expected a finite number .* got 'north'", "malformed"),
    Case(CS, (*OUT, "--checkpoint", "{tmp}/none.zip"), 2, r"--checkpoint: checkpoint .*none.zip does not exist", "missing"),
    Case(CS, (*OUT, "--checkpoint", "{garbage_zip}"), 2, rf"--checkpoint: checkpoint .*garbage.zip {ZIP}", "corrupt"),
    Case(CS, (*OUT, "--checkpoint", "{truncated_zip}"), 2, rf"--checkpoint: checkpoint .*{TRUNCATED_ZIP}", "truncated"),
    Case(CS, (*OUT, "--checkpoint", "{no_sidecar_zip}"), 2, r"lonely.zip: a checkpoint needs the .zip and its .json sidecar", "missing"),
    Case(CS, (*OUT, "--checkpoint", "{bad_sidecar_zip}"), 2, r"bad_sidecar.json: cannot read it as JSON", "corrupt"),
    Case(CS, (*OUT, "--checkpoint", "{low_level_zip}"), 2, r"is a policy of hybrid_env/IiwaBlockAssembly-v0; expected one of hybrid_env/IiwaBlockAssemblyOptions-v0", "conflicting"),
    Case(CS, (*OUT, "--checkpoint", "{configs}/train/ppo_options.yaml"), 2, r"ppo_options.yaml is not a .zip file", "malformed"),
    Case(CS, (*OUT, "--blocks", "2", "--strategies", "dmp_only"), 2, r"dmp_only places one block", "conflicting"),
    Case(CS, (*OUT, "--strategies", "learned_options"), 2, r"learned_options needs --checkpoint PATH.zip", "missing"),
    Case(CS, (*OUT, "--quick", "--nosuch"), 2, r"unrecognized arguments: --nosuch", "unknown"),
    Case(CS, (*OUT, "--backend", "spark"), 2, r"--backend: invalid choice: 'spark' \(choose from 'pool', 'ray'\)", "unknown"),
    Case(CS, (*OUT, "--backend", "ray", "--address", "head"), 2, rf"--address: {ADDRESS}'head'", "malformed"),
    Case(CS, (*OUT, "--backend", "ray", "--address", "127.0.0.1:0"), 2, rf"--address: {ADDRESS}'127.0.0.1:0'", "out of range"),
    Case(CS, (*OUT, "--address", "127.0.0.1:6379"), 2, r"--address: needs --backend ray, got --backend pool", "conflicting"),
    Case(CS, (*OUT, "--strategies", "planning_only", "--episodes", "1", "--no-progress", "--backend", "ray", "--address", CLOSED), 2, rf"cannot reach the Ray cluster at {CLOSED}: .*Connection refused", "missing"),
    # ---------------------------------------------------------------------- scripts.evaluate
    Case(EV, (), 2, r"the following arguments are required: checkpoint", "missing"),
    Case(EV, ("{tmp}/none.zip",), 2, r"argument checkpoint: checkpoint .*none.zip does not exist", "missing"),
    Case(EV, ("{garbage_zip}",), 2, rf"garbage.zip {ZIP}", "corrupt"),
    Case(EV, ("{truncated_zip}",), 2, TRUNCATED_ZIP, "truncated"),
    Case(EV, ("{no_sidecar_zip}",), 2, r"needs the .zip and its .json sidecar", "missing"),
    Case(EV, ("{bad_sidecar_zip}",), 2, r"cannot read it as JSON", "corrupt"),
    Case(EV, ("{dir}",), 2, r"existing is not a .zip file", "malformed"),
    Case(EV, ("--episodes", "0", "{policy}"), 2, rf"--episodes: {INT1}'0'", "out of range"),
    Case(EV, ("--workers", "0", "{policy}"), 2, rf"--workers: {INT1}'0'", "out of range"),
    Case(EV, ("--seed", "-1", "{policy}"), 2, r"--seed: expected an integer from 0 to", "out of range"),
    Case(EV, ("--offset", "-0.1", "{policy}"), 2, r"--offset: expected a finite number >= 0 \(m\), got '-0.1'", "out of range"),
    Case(EV, ("--offset", "nan", "{policy}"), 2, r"--offset: expected a finite number >= 0 \(m\), got 'nan'", "out of range"),
    Case(EV, ("--bias", "1,2", "{policy}"), 2, r"--bias: expected 3 comma-separated finite numbers X,Y,Z", "malformed"),
    Case(EV, ("--bias", "1,2,inf", "{policy}"), 2, r"--bias: expected 3 .* got '1,2,inf'", "out of range"),
    Case(EV, ("--robot", "ur5", "{policy}"), 2, r"--robot: invalid choice: 'ur5'", "unknown"),
    Case(EV, ("--perception", "lidar", "{policy}"), 2, r"--perception: invalid choice: 'lidar'", "unknown"),
    Case(EV, ("--baseline", "magic", "{policy}"), 2, r"--baseline: invalid choice: 'magic'", "unknown"),
    Case(EV, ("--json", "{dir}", "{policy}"), 2, r"argument --json: .* is a folder", "unwritable"),
    Case(EV, ("--json", "{readonly}/e.json", "{policy}"), 2, rf"--json: {READONLY}", "unwritable"),
    Case(EV, ("--json", "{file}/e.json", "{policy}"), 2, rf"--json: {FOLDER}", "unwritable"),
    Case(EV, ("--backend", "spark", "{policy}"), 2, r"--backend: invalid choice: 'spark' \(choose from 'pool', 'ray'\)", "unknown"),
    Case(EV, ("--backend", "ray", "--address", "head:port", "{policy}"), 2, rf"--address: {ADDRESS}'head:port'", "malformed"),
    Case(EV, ("--address", "127.0.0.1:6379", "{policy}"), 2, r"--address: needs --backend ray, got --backend pool", "conflicting"),
    # ------------------------------------------------------------------ scripts.run_assembly
    Case(RA, ("--offset", "nan"), 2, r"--offset: expected a finite number >= 0 \(m\), got 'nan'", "out of range"),
    Case(RA, ("--offset", "-0.1"), 2, r"--offset: expected a finite number >= 0 \(m\), got '-0.1'", "out of range"),
    Case(RA, ("--offset", "inf"), 2, r"--offset: .* got 'inf'", "out of range"),
    Case(RA, ("--width", "0"), 2, r"--width: expected an integer >= 16 \(pixels\)|--width: expected an integer >= 16, got '0'", "out of range"),
    Case(RA, ("--out", "{tmp}/ra", "--width", "2000"), 2, r"--width: expected an integer from 16 to 1280 .*offscreen buffer.*got 2000", "out of range"),
    Case(RA, ("--height", "1e3"), 2, r"--height: expected an integer >= 16, got '1e3'", "malformed"),
    Case(RA, ("--blocks", "0"), 2, r"--blocks: expected an integer from 1 to 4, got '0'", "out of range"),
    Case(RA, ("--blocks", "5"), 2, r"--blocks: expected an integer from 1 to 4, got '5'", "out of range"),
    Case(RA, ("--episodes", "0"), 2, rf"--episodes: {INT1}'0'", "out of range"),
    Case(RA, ("--seed", "-1"), 2, r"--seed: expected an integer from 0 to", "out of range"),
    Case(RA, ("--out", "{tmp}/ra", "--strategy", "dmp_only", "--blocks", "2"), 2, r"dmp_only places one block", "conflicting"),
    Case(RA, ("--robot", "ur5"), 2, r"--robot: invalid choice: 'ur5'", "unknown"),
    Case(RA, ("--strategy", "magic"), 2, r"--strategy: invalid choice: 'magic'", "unknown"),
    Case(RA, ("--out", "{file}"), 2, r"--out: output folder .*plain.txt is not a folder", "unwritable"),
    Case(RA, ("--out", "{file}/sub"), 2, rf"--out: {FOLDER}", "unwritable"),
    Case(RA, ("--out", "{readonly}/sub"), 2, rf"--out: {READONLY}", "unwritable"),
    # ----------------------------------------------------------------------- scripts.move_to
    Case(MT, ("grasp", "--video", "{tmp}/v.avi"), 2, r"--video: output file .*v.avi is not a .mp4 file", "malformed"),
    Case(MT, ("grasp", "--video", "{dir}"), 2, r"--video: output file .*existing is a folder", "unwritable"),
    Case(MT, ("grasp", "--video", "{readonly}/v.mp4"), 2, rf"--video: {READONLY}", "unwritable"),
    Case(MT, ("grasp", "--video", "{file}/v.mp4"), 2, rf"--video: {FOLDER}", "unwritable"),
    Case(MT, ("grasp", "--file", "{tmp}/none.yaml"), 2, r"--file: configuration file .*none.yaml does not exist", "missing"),
    Case(MT, ("grasp", "--file", "{file}"), 2, r"--file: configuration file .*plain.txt is not a .yaml or .yml file", "malformed"),
    Case(MT, ("grasp", "--file", "{garbage_yaml}"), 1, r"garbage.yaml", "corrupt"),
    Case(MT, ("grasp", "--seed", "-1"), 2, r"--seed: expected an integer from 0 to", "out of range"),
    Case(MT, ("grasp", "--seed", "x"), 2, r"--seed: expected an integer from 0 to .* got 'x'", "malformed"),
    Case(MT, ("grasp", "--robot", "ur5"), 2, r"--robot: invalid choice: 'ur5'", "unknown"),
    Case(MT, ("grasp", "--viewer", "--video", "{tmp}/v.mp4"), 2, r"not allowed with argument --viewer", "conflicting"),
    Case(MT, ("nosuchname",), 1, r"unknown goal configuration 'nosuchname'.*valid names: home, grasp, assembly", "unknown"),
    Case(MT, ("grasp", "--start", "nosuch"), 1, r"unknown start configuration 'nosuch'", "unknown"),
    # ----------------------------------------------------------- scripts.store_configuration
    Case(SC, ("--list", "--file", "{tmp}/none.yaml"), 2, r"--file: configuration file .*none.yaml does not exist", "missing"),
    Case(SC, ("--remove", "home", "--file", "{tmp}/none.yaml"), 2, r"none.yaml does not exist", "missing"),
    Case(SC, ("home", "--preset", "home", "--file", "{file}/c.yaml"), 2, rf"--file: {FOLDER}", "unwritable"),
    Case(SC, ("home", "--preset", "home", "--file", "{readonly}/c.yaml"), 2, rf"--file: {READONLY}", "unwritable"),
    Case(SC, ("home", "--preset", "home", "--file", "{dir}"), 2, r"--file: configuration file .*existing is a folder", "unwritable"),
    Case(SC, ("home", "--preset", "home", "--file", "{tmp}/c.txt"), 2, r"c.txt is not a .yaml or .yml file", "malformed"),
    Case(SC, ("bad", "--joints", "nan", *Q[1:]), 2, r"--joints: expected a finite number \(rad\), got 'nan'", "out of range"),
    Case(SC, ("bad", "--joints", "0", "0"), 2, r"--joints: expected 7 arguments", "truncated"),
    Case(SC, ("bad", "--tcp-pose", *POSE[:2], "inf", *POSE[3:]), 2, r"--tcp-pose: expected a finite number, got 'inf'", "out of range"),
    Case(SC, ("bad", "--joints", *Q, "--damping", "-1"), 2, r"--damping: expected a finite number >= 0 \(N·m·s/rad\), got '-1'", "out of range"),
    Case(SC, ("bad", "--joints", *Q, "--preset", "home"), 2, r"--preset: not allowed with argument --joints", "conflicting"),
    Case(SC, ("--list", "--file", "{garbage_yaml}"), 1, r"garbage.yaml", "corrupt"),
    Case(SC, ("2bad", "--preset", "home", "--file", "{tmp}/c.yaml"), 1, r"'2bad'.* not usable as a Python identifier", "malformed"),
    Case(SC, ("--preset", "nosuch"), 2, r"--preset: invalid choice: 'nosuch'", "unknown"),
    Case(SC, ("--list", "--robot", "ur5"), 2, r"--robot: invalid choice: 'ur5'", "unknown"),
    # ---------------------------------------------------------- scripts.record_demonstration
    Case(RD, (), 2, r"the following arguments are required: --kind", "missing"),
    Case(RD, ("--kind", "wave"), 2, r"--kind: invalid choice: 'wave'", "unknown"),
    Case(RD, ("--kind", "grasp", "--seed", "-3"), 2, r"--seed: expected an integer from 0 to .* got '-3'", "out of range"),
    Case(RD, ("--kind", "grasp", "--sample-rate", "50"), 2, r"--sample-rate: expected a finite number >= 100 \(Hz\), got '50'", "out of range"),
    Case(RD, ("--kind", "grasp", "--sample-rate", "nan"), 2, r"--sample-rate: .* got 'nan'", "out of range"),
    Case(RD, ("--kind", "grasp", "--out", "{tmp}/d.txt"), 2, r"--out: demonstration file .*d.txt is not a .npz file", "malformed"),
    Case(RD, ("--kind", "grasp", "--out", "{file}/d.npz"), 2, rf"--out: {FOLDER}", "unwritable"),
    Case(RD, ("--kind", "grasp", "--out", "{readonly}/d.npz"), 2, rf"--out: {READONLY}", "unwritable"),
    Case(RD, ("--kind", "grasp", "--configurations", "{tmp}/none.yaml"), 2, r"--configurations: configuration file .*none.yaml does not exist", "missing"),
    Case(RD, ("--kind", "grasp", "--configurations", "{garbage_yaml}", "--out", "{tmp}/d.npz"), 1, r"garbage.yaml", "corrupt"),
    # --------------------------------------------------------------------- scripts.train_dmp
    Case(TD, (), 2, r"give --kind, or both --demonstration and --out", "missing"),
    Case(TD, ("--kind", "wave"), 2, r"--kind: invalid choice: 'wave'", "unknown"),
    Case(TD, ("--demonstration", "{tmp}/none.npz", "--out", "{tmp}/o.npz"), 2, r"--demonstration: demonstration file .*none.npz does not exist", "missing"),
    Case(TD, ("--demonstration", "{garbage_npz}", "--out", "{tmp}/o.npz"), 2, r"--demonstration: .*garbage.npz cannot be loaded: .*unreadable as npz", "corrupt"),
    Case(TD, ("--demonstration", "{truncated_npz}", "--out", "{tmp}/o.npz"), 2, r"--demonstration: .*truncated.npz cannot be loaded", "truncated"),
    Case(TD, ("--demonstration", "{garbage_yaml}", "--out", "{tmp}/o.npz"), 2, r"garbage.yaml is not a .npz file", "malformed"),
    Case(TD, ("--kind", "grasp", "--n-basis", "0"), 2, rf"--n-basis: {INT1}'0'", "out of range"),
    Case(TD, ("--kind", "grasp", "--dt", "0"), 2, r"--dt: expected a finite number > 0 \(s\), got '0'", "out of range"),
    Case(TD, ("--kind", "grasp", "--dt", "-0.001"), 2, r"--dt: expected a finite number > 0 \(s\), got '-0.001'", "out of range"),
    Case(TD, ("--kind", "grasp", "--cutoff-hz", "nan"), 2, r"--cutoff-hz: expected a finite number > 0 \(Hz\), got 'nan'", "out of range"),
    Case(TD, ("--kind", "grasp", "--end-hold", "-1"), 2, r"--end-hold: expected a finite number >= 0 \(s\)", "out of range"),
    Case(TD, ("--kind", "grasp", "--out", "{file}/o.npz"), 2, rf"--out: {FOLDER}", "unwritable"),
    Case(TD, ("--kind", "grasp", "--out", "{readonly}/o.npz"), 2, rf"--out: {READONLY}", "unwritable"),
    # ------------------------------------------------------------------ scripts.optimise_dmp
    Case(OD, (), 2, r"the following arguments are required: config", "missing"),
    Case(OD, ("{tmp}/none.yaml",), 2, r"argument config: optimisation config .*none.yaml does not exist", "missing"),
    Case(OD, ("{garbage_yaml}",), 2, r"garbage.yaml: not valid YAML", "corrupt"),
    Case(OD, ("{list_yaml}",), 2, r"list.yaml", "malformed"),
    Case(OD, ("{optimise_unwritable}",), 2, rf"optimise_unwritable.yaml: field 'output': {FOLDER}", "unwritable"),
    Case(OD, ("--updates", "-1", "{optimise_unwritable}"), 2, r"--updates: expected an integer >= 0, got '-1'", "out of range"),
    Case(OD, ("--explore", "1,x", "{optimise_unwritable}"), 2, r"--explore: expected one or more comma-separated finite numbers, each > 0, got '1,x'", "malformed"),
    Case(OD, ("--explore", "0,5", "{optimise_unwritable}"), 2, r"--explore: .* got '0,5'", "out of range"),
    Case(OD, ("--explore", "", "{optimise_unwritable}"), 2, r"--explore: .* got ''", "missing"),
    # ------------------------------------------------------------------------- scripts.train
    Case(TR, (), 2, r"the following arguments are required: --config", "missing"),
    Case(TR, ("--config", "{tmp}/none.yaml"), 2, r"--config: training config .*none.yaml does not exist", "missing"),
    Case(TR, ("--config", "{file}"), 2, r"--config: training config .*plain.txt is not a .yaml or .yml file", "malformed"),
    Case(TR, ("--config", "{garbage_yaml}"), 2, r"garbage.yaml: cannot read the training config", "corrupt"),
    Case(TR, ("--config", "{list_yaml}"), 2, r"list.yaml", "malformed"),
    Case(TR, ("--config", "{train_unwritable}"), 2, rf"train_unwritable.yaml: field 'output': {FOLDER}", "unwritable"),
    Case(TR, ("--config", "{train_unwritable}", "--set", "budget"), 2, r"--set: expected KEY=VALUE .* got 'budget'", "malformed"),
    Case(TR, ("--config", "{train_unwritable}", "--set", "=1"), 2, r"--set: expected KEY=VALUE .* got '=1'", "malformed"),
    Case(TR, ("--config", "{train_unwritable}", "--set", "seed=[1"), 2, r"--set: VALUE of 'seed=\[1' is not YAML", "malformed"),
    Case(TR, ("--config", "{train_unwritable}", "--set", "budget.timesteps=-5"), 2, r"budget.timesteps", "out of range"),
    # ---------------------------------------------------------- scripts.plot_learning_curves
    Case(PL, (), 2, r"the following arguments are required: curves, --out", "missing"),
    Case(PL, ("{tmp}/none.json", "--out", "{tmp}/plots"), 2, r"argument curves: curve .*none.json does not exist", "missing"),
    Case(PL, ("{garbage_json}", "--out", "{tmp}/plots"), 2, r"curve .*garbage.json cannot be loaded", "corrupt"),
    Case(PL, ("{truncated_json}", "--out", "{tmp}/plots"), 2, r"curve .*truncated.json cannot be loaded", "truncated"),
    Case(PL, ("{dir}", "--out", "{tmp}/plots"), 2, r"curve .*existing is not a .json file", "malformed"),
    Case(PL, ("--out", "{file}", "{garbage_json}"), 2, r"--out: output folder .*plain.txt is not a folder", "unwritable"),
    Case(PL, ("--out", "{readonly}/plots", "{garbage_json}"), 2, rf"--out: {READONLY}", "unwritable"),
    # -------------------------------------------------------------- scripts.calibrate_camera
    Case(CC, ("--robot", "ur5"), 2, r"--robot: invalid choice: 'ur5'", "unknown"),
    Case(CC, ("--mount-error", "1,2,3"), 2, r"--mount-error: expected 6 comma-separated finite numbers DX,DY,DZ,RX,RY,RZ, each in \[-10, 10\], got '1,2,3'", "malformed"),
    Case(CC, ("--mount-error", "0,0,0,0,0,20"), 2, r"--mount-error: expected 6 .* each in \[-10, 10\], got '0,0,0,0,0,20'", "out of range"),
    Case(CC, ("--poses", "0"), 2, r"--poses: expected an integer from 6 to 10, got '0'", "out of range"),
    Case(CC, ("--out", "{tmp}/c.txt"), 2, r"--out: calibration file .*c.txt is not a .json file", "malformed"),
    Case(CC, ("--report", "{file}/r.json"), 2, rf"--report: {FOLDER}", "unwritable"),
    Case(CC, ("--out", "{tmp}/c.json", "--report", "{tmp}/c.json"), 2, r"--out and --report name the same file .*c.json: give two files", "conflicting"),
    # -------------------------------------------------------------- benchmarks.readme_results
    Case(RR, ("--readme", "{plain_md}"), 2, r"the following arguments are required: --json", "missing"),
    Case(RR, ("--json", "{tmp}/none.json"), 2, r"--json: file .*none.json does not exist", "missing"),
    Case(RR, ("--json", "{garbage_json}"), 2, r"garbage.json is not JSON", "corrupt"),
    Case(RR, ("--json", "{truncated_json}"), 2, r"truncated.json is not JSON", "truncated"),
    Case(RR, ("--json", "{other_json}"), 2, r"not a benchmarks.compare_strategies output", "conflicting"),
    Case(RR, ("--json", "{incomplete_json}"), 2, r"incomplete.json is not a complete compare_strategies output \(KeyError: 'grid'\)", "truncated"),
    Case(RR, ("--json", "{comparison_json}", "--readme", "{tmp}/none.md"), 2, r"--readme: README .*none.md does not exist", "missing"),
    Case(RR, ("--json", "{comparison_json}", "--readme", "{file}"), 2, r"--readme: README .*plain.txt is not a .md file", "malformed"),
    Case(RR, ("--json", "{comparison_json}", "--readme", "{plain_md}"), 2, r"plain.md has no <!-- results:begin --> … <!-- results:end --> block", "missing"),
    # ------------------------------------------------------------------ benchmarks.perception
    Case(PE, (), 2, r"the following arguments are required: --json", "missing"),
    Case(PE, (*OUT, "--workers", "0"), 2, rf"--workers: {INT1}'0'", "out of range"),
    Case(PE, (*OUT, "--figure", "{tmp}/f.jpg"), 2, r"--figure: output file .*f.jpg is not a .png file", "malformed"),
    Case(PE, (*OUT, "--figure", "{file}/f.png"), 2, rf"--figure: {FOLDER}", "unwritable"),
    Case(PE, (*OUT, "--address", "127.0.0.1:6379"), 2, r"--address: needs --backend ray, got --backend pool", "conflicting"),
    # ---------------------------------------------------------------------- benchmarks.safety
    Case(SA, (), 2, r"the following arguments are required: --json", "missing"),
    Case(SA, (*OUT, "--robots", "ur5"), 2, r"--robots: unknown robot 'ur5'; accepted: iiwa14, iiwa7", "unknown"),
    Case(SA, (*OUT, "--scenarios", "elbow_push,meteor"), 2, r"--scenarios: unknown scenario 'meteor'; accepted: dmp_only_seed1, obstacle_in_reach", "unknown"),
    Case(SA, (*OUT, "--seed", "-1"), 2, r"--seed: expected an integer from 0 to .* got '-1'", "out of range"),
    Case(SA, (*OUT, "--backend", "ray", "--address", "127.0.0.1:0"), 2, rf"--address: {ADDRESS}'127.0.0.1:0'", "out of range"),
    # ---------------------------------------------------------- benchmarks.vec_env_throughput
    Case(VE, (), 2, r"the following arguments are required: --json", "missing"),
    Case(VE, (*OUT, "--n-envs", "0"), 2, rf"--n-envs: {INT1}'0'", "out of range"),
    Case(VE, (*OUT, "--steps", "1.5"), 2, rf"--steps: {INT1}'1.5'", "malformed"),
    Case(VE, (*OUT, "--config", "{tmp}/none.yaml"), 2, r"--config: training config .*none.yaml does not exist", "missing"),
    Case(VE, (*OUT, "--config", "{garbage_yaml}"), 2, r"garbage.yaml: cannot read the training config", "corrupt"),
    Case(VE, (*OUT, "--address", "head"), 2, r"--address: expected auto, local, HOST:PORT or ray://HOST:PORT, got 'head'", "malformed"),
    # -------------------------------------------------------------------- benchmarks.site_yaw
    Case(SY, (), 2, r"the following arguments are required: --json", "missing"),
    Case(SY, (*OUT, "--seeds", "0"), 2, rf"--seeds: {INT1}'0'", "out of range"),
    Case(SY, (*OUT, "--yaws", "abc"), 2, r"--yaws: expected a finite number in \[-180, 180\] \(deg\), got 'abc'", "malformed"),
    Case(SY, (*OUT, "--offset", "-1"), 2, r"--offset: expected a finite number in \[0, 0.2\] \(m\), got '-1'", "out of range"),
    Case(SY, ("--json", "{tmp}/out.txt"), 2, r"--json: output file .*out.txt is not a .json file", "malformed"),
    # ----------------------------------------------------------------- benchmarks.grasp_reach
    Case(GR, (), 2, r"the following arguments are required: --json", "missing"),
    Case(GR, (*OUT, "--seeds", "0"), 2, rf"--seeds: {INT1}'0'", "out of range"),
    Case(GR, (*OUT, "--robots", "ur5"), 2, r"--robots: invalid choice: 'ur5' \(choose from 'iiwa7', 'iiwa14'\)", "unknown"),
    Case(GR, ("--json", "{tmp}/out.txt"), 2, r"--json: output file .*out.txt is not a .json file", "malformed"),
    # ------------------------------------------------------------------ benchmarks.robustness
    Case(RB, (), 2, r"the following arguments are required: --json", "missing"),
    Case(RB, (*OUT, "--points", "noise_3"), 2, r"--points: unknown robustness point 'noise_3'; accepted: noise, bias, patches, yaw, noise_0", "unknown"),
    Case(RB, (*OUT, "--points", ","), 2, r"--points: expected one or more comma-separated robustness point names", "missing"),
    Case(RB, (*OUT, "--strategies", "learned_options"), 2, r"learned_options needs --checkpoint PATH.zip", "missing"),
    Case(RB, (*OUT, "--episodes", "0"), 2, rf"--episodes: {INT1}'0'", "out of range"),
    Case(RB, ("--json", "{tmp}/out.txt"), 2, r"--json: output file .*out.txt is not a .json file", "malformed"),
    # ---------------------------------------------------------------- benchmarks.ray_overhead
    Case(RO, (), 2, r"the following arguments are required: --json", "missing"),
    Case(RO, (*OUT, "--strategies", "magic"), 2, r"--strategies: unknown strategy 'magic'; accepted: planning_only", "unknown"),
    Case(RO, (*OUT, "--strategies", ","), 2, r"--strategies: expected one or more comma-separated strategy names", "missing"),
    Case(RO, (*OUT, "--episodes", "0"), 2, rf"--episodes: {INT1}'0'", "out of range"),
    Case(RO, ("--json", "{tmp}/o.csv"), 2, r"--json: output file .*o.csv is not a .json file", "malformed"),
    # ----------------------------------------------------------------- benchmarks.skill_steps
    Case(SS, (*OUT, "--episodes", "-1"), 2, r"--episodes: expected an integer >= 0, got '-1'", "out of range"),
    # ------------------------------------------------ benchmarks writing one JSON file each
    *(
        Case(module, args, 2, message, kind)
        for module in JSON_BENCHMARKS
        for args, message, kind in (
            (("--json", "{dir}"), r"argument --json: output file .*existing is a folder", "unwritable"),
            (("--json", "{file}/o.json"), rf"argument --json: {FOLDER}", "unwritable"),
            (("--json", "{readonly}/o.json"), rf"argument --json: {READONLY}", "unwritable"),
            (("--json", "{tmp}/o.csv"), r"--json: output file .*o.csv is not a .json file", "malformed"),
            ((*OUT, "--quick", "--nosuch"), r"unrecognized arguments: --nosuch", "unknown"),
        )
    ),
    # ---------------------------------------------------------------- the low-level env
    Case(LOW, {"robot": "ur5"}, "UnknownRobotError", r"unknown robot 'ur5'; accepted values: iiwa7, iiwa14", "unknown"),
    Case(LOW, {"perception": "lidar"}, "PerceptionSpecError", r"unknown perception 'lidar'", "unknown"),
    Case(LOW, {"perception": "position_only", "perception_noise": -1.0}, "PerceptionSpecError", r"noise_std must be finite and >= 0 m, got -1.0", "out of range"),
    Case(LOW, {"perception": "position_only", "perception_noise": float("nan")}, "PerceptionSpecError", r"noise_std must be finite and >= 0 m, got nan", "out of range"),
    Case(LOW, {"perception": "position_only", "perception_bias": (1.0, 2.0)}, "PerceptionSpecError", r"bias must be three finite numbers \(m\), got \(1.0, 2.0\)", "truncated"),
    Case(LOW, {"perception": "position_only", "perception_bias": (float("nan"), 0.0, 0.0)}, "PerceptionSpecError", r"bias must be three finite numbers", "out of range"),
    Case(LOW, {"perception": "exact", "perception_bias": (0.1, 0.0, 0.0)}, "PerceptionSpecError", r"apply to 'position_only' perception only", "conflicting"),
    Case(LOW, {"pick_offset": -0.1}, "EnvSpecError", r"pick_offset must be a range >= 0 m .*got -0.1", "out of range"),
    Case(LOW, {"place_offset": float("nan")}, "EnvSpecError", r"place_offset must be a range >= 0 m .*got nan", "out of range"),
    Case(LOW, {"pick_offset": ((0.2, 0.1), (0.0, 0.0))}, "EnvSpecError", r"pick_offset must be a range", "malformed"),
    Case(LOW, {"pick_offset": (0.1, 0.2, 0.3)}, "EnvSpecError", r"pick_offset must be a range", "malformed"),
    Case(LOW, {"n_blocks": 0}, "BlockSpecError", r"n_blocks must be from 1 to 4, got 0", "out of range"),
    Case(LOW, {"n_blocks": 9}, "BlockSpecError", r"n_blocks must be from 1 to 4, got 9", "out of range"),
    Case(LOW, {"n_blocks": 1.5}, "BlockSpecError", r"n_blocks must be an integer from 1 to 4, got 1.5", "malformed"),
    Case(LOW, {"block_seed": -1}, "BlockSpecError", r"block seed must be a non-negative integer, got -1", "out of range"),
    Case(LOW, {"reward_type": "x"}, "EnvSpecError", r"unknown reward_type 'x'; accepted: sparse, dense", "unknown"),
    Case(LOW, {"control_freq": 0}, "EnvSpecError", r"control_freq must be a positive number of Hz, got 0", "out of range"),
    Case(LOW, {"control_freq": float("inf")}, "EnvSpecError", r"control_freq must be a positive number of Hz, got inf", "out of range"),
    Case(LOW, {"control_freq": 30}, "EnvSpecError", r"control period 1/30 s must be a whole number of 0.001 s physics steps", "malformed"),
    Case(LOW, {"impedance_mode": "x"}, "EnvSpecError", r"unknown impedance_mode 'x'; accepted: fixed, variable", "unknown"),
    Case(LOW, {"stiffness": (1.0, 2.0)}, "GainError", r"stiffness must be 6 numbers.*got shape \(2,\)", "truncated"),
    Case(LOW, {"stiffness": (-1.0,) * 6}, "GainError", r"stiffness\[0\] = -1.0 is outside the accepted range \[0, 5000\] N/m", "out of range"),
    Case(LOW, {"render_mode": "x"}, "EnvSpecError", r"unknown render_mode 'x'; accepted: None, human", "unknown"),
    Case(LOW, {"width": 0}, "EnvSpecError", r"width and height must be integers in \[16, 4096\], got 0, 480", "out of range"),
    Case(LOW, {"height": 5000}, "EnvSpecError", r"width and height must be integers in \[16, 4096\], got 480, 5000", "out of range"),
    Case(LOW, {"width": 100.5}, "EnvSpecError", r"width and height must be integers .*got 100.5", "malformed"),
    Case(LOW, {"camera": "side"}, "EnvSpecError", r"unknown camera 'side'; accepted: front, top", "unknown"),
    Case(LOW, {"nosuch": 1}, "TypeError", r"unexpected keyword argument 'nosuch'", "unknown"),
    # ---------------------------------------------------------------- the options env
    Case(OPT, {"options": []}, "EnvSpecError", r"options must name at least one option", "missing"),
    Case(OPT, {"options": ["dance"]}, "EnvSpecError", r"unknown option 'dance' in options; accepted \(iiwa14 library\): reach\(home\)", "malformed"),
    Case(OPT, {"options": ["reach(nosuch)"]}, "EnvSpecError", r"unknown option 'reach\(nosuch\)' in options; accepted .*fine\(grasp\)", "unknown"),
    Case(OPT, {"correction_scale": (1.0,)}, "EnvSpecError", r"correction_scale must be four finite numbers >= 0", "truncated"),
    Case(OPT, {"correction_scale": (float("nan"), 1.0, 1.0, 1.0)}, "EnvSpecError", r"correction_scale must be four finite numbers >= 0", "out of range"),
    Case(OPT, {"corrected_options": ["fine(nosuch)"]}, "EnvSpecError", r"corrected_options \['fine\(nosuch\)'\] are not among the options", "unknown"),
    Case(OPT, {"mask_unavailable": True}, "EnvSpecError", r"mask_unavailable needs parameterised=True", "conflicting"),
    Case(OPT, {"max_option_time": 0}, "EnvSpecError", r"max_option_time must be a positive number of seconds, got 0", "out of range"),
    Case(OPT, {"max_option_time": float("nan")}, "EnvSpecError", r"max_option_time must be a positive number of seconds, got nan", "out of range"),
    Case(OPT, {"library": "{tmp}/none.yaml"}, "FileFormatError", r"none.yaml: cannot read the option library", "missing"),
    Case(OPT, {"library": "{garbage_yaml}"}, "FileFormatError", r"garbage.yaml", "corrupt"),
    Case(OPT, {"reward_type": "x"}, "EnvSpecError", r"unknown reward_type 'x'; accepted: sparse, dense, stage", "unknown"),
    Case(OPT, {"robot": "ur5"}, "UnknownRobotError", r"unknown robot 'ur5'", "unknown"),
    Case(OPT, {"pick_offset": -1.0}, "EnvSpecError", r"pick_offset must be a range >= 0 m .*got -1.0", "out of range"),
    Case(OPT, {"nosuch": 1}, "TypeError", r"unexpected keyword argument 'nosuch'", "unknown"),
]
# fmt: on
"""Every bad-input case (see the module docstring)."""
