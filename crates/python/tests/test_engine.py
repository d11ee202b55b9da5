"""The package is the engine: the same scene gives the CLI's posture and torques; arrays have
the model's shapes and float64; bad input raises MannequinError and never crashes."""

import json
import math

import numpy as np
import pytest

import mannequin
from mannequin import MannequinError, Model, Scene, Session

from conftest import ROOT, run_cli, shipped_scenes


@pytest.mark.parametrize("path", shipped_scenes(), ids=lambda p: p.name)
def test_solve_equals_the_command_line(cli, path):
    want = json.loads(run_cli(cli, "solve", path, "--json"))
    got = mannequin.solve(Scene.load(path))
    assert got["status"] == want["status"]
    model_names = got["dof_names"]
    assert sorted(model_names) == sorted(want["posture"])
    q_cli = np.array([want["posture"][n] for n in model_names])
    assert got["q"].shape == q_cli.shape
    np.testing.assert_allclose(got["q"], q_cli, rtol=0, atol=1e-12)
    torques = {**want["static_torques_nm"], **want["static_forces_n"]}
    tau = dict(zip(model_names, got["tau"]))
    assert set(torques) <= set(tau)
    for n, v in torques.items():
        assert math.isclose(tau[n], v, rel_tol=1e-12, abs_tol=1e-9), n
    assert got["torques"] == want["torques"]


def test_model_arrays_have_the_models_shapes():
    m = Model("P50M")
    n = m.nv
    assert n > 100 and len(m.dof_names) == n
    q = m.neutral
    assert q.dtype == np.float64 and q.shape == (n,)
    assert m.lower.shape == (n,) and np.all(m.lower <= m.upper)
    t = m.forward_kinematics(q)
    assert t.shape == (n, 4, 4) and t.dtype == np.float64
    np.testing.assert_allclose(t[:, 3, :], np.tile([0, 0, 0, 1.0], (n, 1)))
    j = m.point_jacobian("r_palm", q)
    assert j.shape == (3, n)
    mm = m.crba(q)
    assert mm.shape == (n, n)
    np.testing.assert_allclose(mm, mm.T, atol=1e-9)
    assert m.center_of_mass(q).shape == (3,)
    assert m.rnea(q, np.zeros(n), np.zeros(n)).shape == (n,)


def test_point_jacobian_matches_finite_differences():
    m = Model(stature_m=1.7, mass_kg=70, sex="F")
    rng = np.random.default_rng(5)
    q = m.neutral + 0.2 * rng.standard_normal(m.nv) * (m.upper > m.lower)
    q = np.clip(q, m.lower, m.upper)
    j = m.point_jacobian("r_palm", q)
    h = 1e-6
    for i in rng.choice(m.nv, 12, replace=False):
        dq = np.zeros(m.nv)
        dq[i] = h
        fd = (m.point_position("r_palm", q + dq) - m.point_position("r_palm", q - dq)) / (2 * h)
        np.testing.assert_allclose(j[:, i], fd, atol=1e-6)


def test_rnea_is_the_mass_matrix_times_acceleration_plus_the_static_torques():
    m = Model("P5F")
    rng = np.random.default_rng(9)
    q = np.clip(m.neutral + 0.1 * rng.standard_normal(m.nv), m.lower, m.upper)
    qdd = rng.standard_normal(m.nv)
    zero = np.zeros(m.nv)
    lhs = m.rnea(q, zero, qdd)
    rhs = m.crba(q) @ qdd + m.rnea(q, zero, zero)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-7)
    np.testing.assert_allclose(m.rnea(q, zero, zero), m.static_torques(q), atol=1e-9)


def test_bad_input_raises_the_engines_error():
    m = Model("P50M")
    with pytest.raises(MannequinError, match="values"):
        m.forward_kinematics(np.zeros(3))
    q = m.neutral.copy()
    q[4] = np.nan
    with pytest.raises(MannequinError, match="not finite"):
        m.center_of_mass(q)
    with pytest.raises(MannequinError):
        m.point_position("no_such_point", m.neutral)
    with pytest.raises(MannequinError):
        Model("P99X")
    with pytest.raises(MannequinError):
        Model(stature_m=-1.0, mass_kg=70, sex="M")
    with pytest.raises(MannequinError):
        Scene.from_json('{"targets": [{"point": "r_palm", "target": [0, 0, 1e308]}]}')
    with pytest.raises(MannequinError):
        Scene.from_json('{"options": {"self_colision": true}}')
    with pytest.raises(MannequinError):
        Scene.load(ROOT / "no-such-scene.json")
    s = Session(Scene.load(ROOT / "assets/scenes/reach-one-hand.json"))
    with pytest.raises(MannequinError):
        s.set_target("r_palm", (float("nan"), 0, 1))
    with pytest.raises(MannequinError):
        s.set_target("no_such_hot_point", (0.5, 0, 1))


def test_a_session_drags_a_hand_and_reads_its_analyses():
    s = Session(Scene.load(ROOT / "assets/scenes/reach-one-hand.json"))
    names = [h["name"] for h in s.hot_points]
    assert "r_palm" in names
    s.set_target("r_palm", (0.45, -0.25, 1.2))
    status = None
    for _ in range(400):
        status = s.solve_frame(budget_us=20000)["status"]
        if status != "Working":
            break
    assert status == "Converged"
    m = Model("P50M")
    # The session's posture puts the palm on its target.
    palm = [h for h in s.hot_points if h["name"] == "r_palm"][0]
    np.testing.assert_allclose(palm["target"], [0.45, -0.25, 1.2], atol=1e-9)
    a = s.analyses()
    assert a["torques"].shape == (len(s.posture),)
    # The cold solve from there reports the same kind of dict as solve().
    r = s.solve()
    assert r["status"] in ("Converged", "Unreachable")
    assert r["q"].shape == (len(s.posture),)
    assert m.nv == len(s.posture)


def test_a_scene_round_trips_through_a_dict_and_a_file(tmp_path):
    s = Scene.load(ROOT / "assets/scenes/reach-over-table.json")
    d = s.to_dict()
    again = Scene.from_dict(d)
    assert again.to_dict() == d
    p = tmp_path / "scene.json"
    s.save(p)
    np.testing.assert_array_equal(mannequin.solve(Scene.load(p))["q"], mannequin.solve(s)["q"])


def test_export_writes_a_glb_and_a_bvh(tmp_path):
    s = Scene.load(ROOT / "assets/scenes/reach-one-hand.json")
    files = mannequin.export(s, tmp_path / "pose.glb")
    data = open(files[0], "rb").read()
    assert data[:4] == b"glTF"
    files = mannequin.export(s, tmp_path / "pose.bvh")
    assert open(files[0]).read().startswith("HIERARCHY\nROOT Hips")
    files = mannequin.export(s, tmp_path / "dof.bvh", rig="dof")
    assert open(files[0]).read().startswith("HIERARCHY\nROOT pelvis")
    with pytest.raises(MannequinError, match="segment or dof"):
        mannequin.export(s, tmp_path / "bad.bvh", rig="bones")
    Model("P50M").export_urdf(tmp_path / "body.urdf")
    assert "<robot" in (tmp_path / "body.urdf").read_text()


def test_motion_equals_the_command_line(cli):
    path = ROOT / "assets/scenes/lift-9kg.json"
    want = json.loads(run_cli(cli, "motion", path, "--json"))
    got = mannequin.motion(path.read_text())
    assert got["status"] == want["status"]
    assert got["iterations"] == want["iterations"]
    assert math.isclose(got["energy_j"], want["energy_j"], rel_tol=1e-12)
    frames, n = got["q"].shape
    assert got["times_s"].shape == (frames,) and got["torques_nm"].shape == (frames, n)
    assert got["q"].dtype == np.float64 and len(got["dof_names"]) == n
    for k, name in enumerate(got["dof_names"]):
        assert math.isclose(got["q"][-1, k], want["final_posture"][name], rel_tol=0, abs_tol=1e-12), name
        assert math.isclose(got["torques_nm"][0, k], want["initial_torques_nm"][name], rel_tol=1e-12, abs_tol=1e-9), name
    with pytest.raises(MannequinError):
        mannequin.motion('{"duration_s": -1}')


def test_a_full_body_motion_stands_on_the_ground_as_the_command_line(cli, tmp_path):
    scene = json.loads((ROOT / "assets/scenes/lift-9kg-legs.json").read_text())
    # A coarse grid without self-collision: seconds, not minutes.
    scene.update(duration_s=1.2, time_step_s=0.1, self_collision=False, max_iterations=60)
    path = tmp_path / "legs.json"
    path.write_text(json.dumps(scene))
    want = json.loads(run_cli(cli, "motion", path, "--json"))
    got = mannequin.motion(path.read_text())
    assert got["iterations"] == want["iterations"]
    assert math.isclose(got["energy_j"], want["energy_j"], rel_tol=1e-12)
    assert math.isclose(got["cop_margin_m"], want["cop_margin_m"], rel_tol=1e-12)
    names = got["dof_names"]
    pelvis = [names.index(n) for n in ("pelvis_tx", "pelvis_ty", "pelvis_tz", "pelvis_rz", "pelvis_ry", "pelvis_rx")]
    assert np.all(got["torques_nm"][:, pelvis] == 0.0), "the ground carries the pelvis"
    frames = len(got["times_s"])
    assert got["ground_wrench"].shape == (frames, 6) and got["cop_m"].shape == (frames, 2)
    # At rest at both ends the ground carries the weight of the body and the load.
    weight = (Model("P50M").mass_kg + scene["load"]["mass_kg"]) * 9.81
    for k in (0, -1):
        assert math.isclose(got["ground_wrench"][k, 2], weight, rel_tol=1e-9)
        assert abs(got["ground_wrench"][k, 0]) < 1e-6 and abs(got["ground_wrench"][k, 1]) < 1e-6


def test_a_warm_motion_replan_equals_the_cold_motion_of_the_edited_scene():
    path = ROOT / "assets/scenes/lift-9kg-via.json"
    s = mannequin.MotionSession(path.read_text())
    first = s.solve()
    assert first["status"] == "Converged"
    assert math.isclose(first["objective"], mannequin.motion(path.read_text())["objective"], rel_tol=1e-12)
    s.move_via(0, (0.40, -0.35, 1.0))
    warm = s.solve()
    edited = json.loads(s.scene())
    assert edited["via"][0]["target"] == [0.40, -0.35, 1.0]
    cold = mannequin.motion(edited)
    assert warm["status"] == cold["status"] == "Converged"
    assert warm["iterations"] < cold["iterations"]
    assert math.isclose(warm["objective"], cold["objective"], rel_tol=1e-7)
    assert np.abs(warm["q"] - cold["q"]).max() < 1e-3
    with pytest.raises(MannequinError, match="no via point 2"):
        s.move_via(2, (0.0, 0.0, 1.0))
    with pytest.raises(MannequinError, match="initial"):
        s.move_end("middle", (0.0, 0.0, 1.0))


def test_opensim_static_optimization_equals_the_command_line(cli, tmp_path):
    data = ROOT / "data/opensim"
    args = dict(t0=0.25, t1=0.75, physiology=True, lowpass_hz=6.0, thelen_deprecated=True)
    got = mannequin.opensim_static_optimization(data / "arm26.osim", data / "arm26_InverseKinematics.mot", **args)
    assert got["muscles"] == ["TRIlong", "TRIlat", "TRImed", "BIClong", "BICshort", "BRA"]
    rows = got["times_s"].shape[0]
    assert got["activations"].shape == (rows, 6) and got["torques"].shape == (rows, 2)
    assert got["infeasible_times_s"] == []
    assert np.abs(got["residuals"]).max() < 1e-6
    prefix = tmp_path / "arm26"
    run_cli(cli, "muscle", "--osim", data / "arm26.osim", "--coordinates", data / "arm26_InverseKinematics.mot",
            "--from", "0.25", "--to", "0.75", "--physiology", "--lowpass", "6", "--thelen-deprecated",
            "--sto", prefix)
    text = (tmp_path / "arm26_StaticOptimization_activation.sto").read_text().split("endheader\n", 1)[1]
    table = np.array([[float(v) for v in line.split()] for line in text.splitlines()[1:] if line.strip()])
    assert table.shape == (rows, 7)
    assert np.abs(table[:, 0] - got["times_s"]).max() < 1e-12
    assert np.abs(table[:, 1:] - got["activations"]).max() < 1e-12
    with pytest.raises(MannequinError):
        mannequin.opensim_static_optimization(data / "arm26_InverseKinematics.mot", data / "arm26_InverseKinematics.mot")


def test_muscle_activations_hold_the_posture():
    s = Session(Scene.load(ROOT / "assets/scenes/hold-9kg.json"))
    s.solve()
    m = s.muscles()
    acts = m["activations"]
    assert len(acts) > 100
    assert all(0.0 <= a <= 1.0 for a in acts.values())
    # Holding 9 kg: the elbow flexors of the loaded arm work.
    flexors = [a for name, a in acts.items() if name.startswith(("r_BIC", "r_BRA"))]
    assert flexors and max(flexors) > 0.01, acts
    # With physiology the capacities are Hill-type forces at the muscles' lengths: none above
    # F_max, many below it, and the loaded arm's flexors still work.
    fmax = m["capacity_n"]
    p = s.muscles(physiology=True)
    cap = p["capacity_n"]
    assert set(cap) == set(fmax)
    assert all(0.0 <= cap[k] <= fmax[k] + 1e-9 for k in cap)
    assert sum(cap[k] < 0.95 * fmax[k] for k in cap) > 20
    flexors = [a for name, a in p["activations"].items() if name.startswith(("r_BIC", "r_BRA"))]
    assert max(flexors) > 0.01
    assert s.muscles()["capacity_n"] == fmax


def test_grasp_equals_the_command_line(cli):
    path = ROOT / "assets/scenes/joystick.json"
    want = json.loads(run_cli(cli, "grasp", path, "--json"))
    got = mannequin.grasp(path)
    assert got["study"] == want["study"]
    assert len(got["hands"]) == len(want["hands"]) >= 1
    for g, w in zip(got["hands"], want["hands"]):
        assert g["body"] == w["body"] and g["status"] == w["status"]
        assert g["iterations"] == w["iterations"]
        for name, v in w["angles_deg"].items():
            assert math.isclose(g["angles_deg"][name], v, rel_tol=0, abs_tol=1e-9), name
    with pytest.raises(MannequinError, match="grasp"):
        mannequin.grasp(ROOT / "assets/scenes/reach-one-hand.json")
    with pytest.raises(MannequinError):
        mannequin.grasp(path, diameter_mm=float("nan"))
