"""A cross-validation end to end on a tiny two-domain data set made by the real pipeline."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from citf_core.crossval import Protocol, Recipe, run_cv
from citf_core.crossval.fold import RESULT_FILE, fold_dir
from citf_core.crossval.protocol import Stage
from citf_core.features import FeatureConfig
from citf_core.sampling import SamplerConfig
from citf_core.sampling.pipeline import SplitRule, write_samples
from citf_core.sampling.shards import load_split
from tests.citf_core.sampling.test_pipeline import _table
from tests.citf_core.training.conftest import TINY_CITF

HIGHWAY = [f"hw-{n}_{k}" for n in (1, 2, 3, 4) for k in (1, 2)] + ["hw-1_1~mirror", "hw-2_1~smooth"]
URBAN = [f"city-{n}" for n in (1, 2, 3)]


@pytest.fixture(scope="module")
def domains(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = {}
    for name, recordings in (("highway", HIGHWAY), ("urban", URBAN)):
        folder = tmp_path_factory.mktemp(name)
        recs = [(r, _table(r, n=3, seconds=12.0)) for r in recordings]
        write_samples(recs, folder, SamplerConfig(), FeatureConfig(), SplitRule(), stride=4)
        out[name] = folder
    return out


def _protocol(domains: dict[str, Path], folds: int = 3) -> Protocol:
    from citf_core.crossval.protocol import Domain

    return Protocol(
        (
            Domain("highway", (domains["highway"],), r"hw-(\d+)_"),
            Domain("urban", (domains["urban"],), r"city-(\d+)"),
        ),
        folds=folds,
        draws=200,
    )


def test_physics_recipe_scores_every_recording_once(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    report = run_cv(_protocol(domains), Recipe("idm", "idm"), tmp_path / "idm")
    hw = report["domains"]["highway"]
    assert hw["recordings"] == 8 and hw["groups"] == 4  # the derived copies are never scored
    assert sum(f["windows"] for f in hw["per_fold"]) == hw["windows"]
    assert report["fold_groups"]["highway"] == {"0": ["1", "2"], "1": ["3"], "2": ["4"]}
    assert report["domains"]["urban"]["recordings"] == 3
    # the tracks move at constant velocity: CV is exact, the IDM brakes for its leader
    assert hw["cv_on_same_windows"]["ade_m"] == pytest.approx(0.0, abs=1e-4)
    assert hw["metrics"]["ade_m"]["value"] > 0.1
    for h, entry in hw["metrics"]["rmse_m"].items():
        if hw["points_at_horizon"][h]:
            assert entry["ci"][0] <= entry["value"] <= entry["ci"][1]
    assert json.loads((tmp_path / "idm" / "cv.json").read_text()) == report


def test_trained_recipe_runs_per_fold_and_resumes(domains: dict[str, Path], tmp_path: Path) -> None:
    train = {"epochs": 1, "batch_size": 16, "threads": 1, "model_config": TINY_CITF}
    recipe = Recipe("tiny", "citf", (Stage(("real",), train),))
    out = tmp_path / "tiny"
    report = run_cv(_protocol(domains), recipe, out, folds=[0, 2])
    assert report["folds_scored"] == [0, 2] and not report["complete"]
    summary = json.loads((fold_dir(out, 0) / "stage-0" / "summary.json").read_text())
    assert summary["train_folds"] == [2] and summary["val_fold"] == 1  # test 0, inner val 1
    # the fold's training windows: groups of fold 2 (hw 4, city 3) only, no test window
    scored = np.load(fold_dir(out, 0) / RESULT_FILE)
    assert set(scored["highway/recordings"]) == {"hw-1_1", "hw-1_2", "hw-2_1", "hw-2_2"}
    before = (fold_dir(out, 0) / RESULT_FILE).stat().st_mtime_ns
    again = run_cv(_protocol(domains), recipe, out, folds=[0, 2])
    assert (fold_dir(out, 0) / RESULT_FILE).stat().st_mtime_ns == before  # not rerun
    assert again["domains"] == report["domains"]


def test_bad_protocols_are_refused_before_anything_is_written(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "bad"
    with pytest.raises(ValueError, match="domain urban: 3 recording groups cannot fill 4 folds"):
        run_cv(_protocol(domains, folds=4), Recipe("cv", "cv"), out)
    from citf_core.crossval.protocol import Domain

    wrong = Protocol((Domain("highway", (domains["highway"],), r"US101-(\d+)_"),), folds=2)
    with pytest.raises(ValueError, match="does not match the group regex"):
        run_cv(wrong, Recipe("cv", "cv"), out)
    with pytest.raises(ValueError, match="folds to run"):
        run_cv(_protocol(domains), Recipe("cv", "cv"), out, folds=[3])
    assert not out.exists()


def test_derived_copies_are_trained_on_only_when_the_recipe_asks(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    train = {"epochs": 1, "batch_size": 16, "threads": 1, "model_config": TINY_CITF}
    counts = {}
    for derived in ((), ("mirror",), ("smooth",), ("mirror", "smooth")):
        recipe = Recipe("m", "citf", (Stage(("real",), train),), select="last", derived=derived)
        out = tmp_path / ("-".join(derived) or "none")
        report = run_cv(_protocol(domains), recipe, out, folds=[1])
        summary = json.loads((fold_dir(out, 1) / "stage-0" / "summary.json").read_text())
        counts[derived] = summary["train_samples"]
        assert report["domains"]["highway"]["recordings"] == 2  # hw-3_1, hw-3_2
    # training folds 0 and 2 (hw groups 1, 2, 4 and city 1, 3), plus hw-1_1~mirror and
    # hw-2_1~smooth as the recipe asks
    names = load_split(domains["highway"], "train").recording.tolist()
    mirror, smooth = names.count("hw-1_1~mirror"), names.count("hw-2_1~smooth")
    assert mirror and smooth
    assert counts[("mirror",)] == counts[()] + mirror
    assert counts[("smooth",)] == counts[()] + smooth
    assert counts[("mirror", "smooth")] == counts[()] + mirror + smooth
    thin = Recipe("m", "citf", (Stage(("real",), train),), select="last", derived=("thin",))
    with pytest.raises(ValueError, match=r"derived copies \['thin'\].*--thin"):
        run_cv(_protocol(domains), thin, tmp_path / "thin")


def test_short_history_windows_are_trained_on_and_recorded_never_scored(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    from citf_core.sampling.pipeline import Derive

    short = {**domains, "highway": tmp_path / "hw-short"}
    recs = [(r, _table(r, n=3, seconds=12.0)) for r in HIGHWAY]
    derive = Derive(("short",), short_history_s=1.0)
    write_samples(recs, short["highway"], SamplerConfig(), FeatureConfig(), SplitRule(),
                  stride=4, derive=derive)  # fmt: skip
    train = {"epochs": 1, "batch_size": 16, "threads": 1, "model_config": TINY_CITF}
    runs = {}
    for derived in ((), ("short",)):
        recipe = Recipe("s", "citf", (Stage(("real",), train),), select="last", derived=derived)
        out = tmp_path / ("-".join(derived) or "none")
        report = run_cv(_protocol(short), recipe, out, folds=[1])
        summary = json.loads((fold_dir(out, 1) / "stage-0" / "summary.json").read_text())
        runs[derived] = (report["domains"]["highway"], summary)
    (plain, without), (young, with_short) = runs[()], runs[("short",)]
    assert young["windows"] == plain["windows"] and young["recordings"] == plain["recordings"]
    names = load_split(short["highway"], "train").recording.tolist()
    # the training folds' (groups 1, 2, 4): the short copies of their copies too
    added = sum(n.endswith("~short") and not n.startswith("hw-3") for n in names)
    assert added and with_short["train_samples"] == without["train_samples"] + added
    assert (with_short["derived"], with_short["short_history_s"]) == (["short"], 1.0)
    assert (without["derived"], without["short_history_s"]) == ([], None)
    with pytest.raises(ValueError, match=r"\['short'\].*--short-history SECONDS"):
        run_cv(_protocol(domains), recipe, tmp_path / "no-short")


def test_a_recipe_file_names_its_derived_copies(tmp_path: Path) -> None:
    stages = [{"data": ["real"], "train": {"epochs": 1}}]
    path = tmp_path / "r.json"
    for body, derived in (
        ({"mirror": True}, ("mirror",)),
        ({"derived": ["smooth", "thin"]}, ("smooth", "thin")),
        ({"mirror": True, "derived": ["thin"]}, ("thin", "mirror")),
        ({}, ()),
    ):
        path.write_text(json.dumps({"model": "citf", "stages": stages, **body}))
        recipe = Recipe.from_spec(str(path))
        assert recipe.derived == derived and recipe.to_dict()["derived"] == list(derived)
    for body, match in (
        ({"derived": ["blur"]}, "distinct kinds"),
        ({"derived": ["thin", "thin"]}, "distinct kinds"),
        ({"derived": "thin"}, "list of names"),
        ({"mirror": "yes"}, "true or false"),
    ):
        path.write_text(json.dumps({"model": "citf", "stages": stages, **body}))
        with pytest.raises(ValueError, match=match):
            Recipe.from_spec(str(path))


def test_a_model_trained_elsewhere_is_scored_as_it_is(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    shipped = Path("models/citf-default")
    if not (shipped / "model.ts").is_file():
        pytest.skip("the shipped model is not in this checkout")
    report = run_cv(_protocol(domains), Recipe.from_spec(str(shipped)), tmp_path / "shipped")
    assert report["recipe"]["model"] == str(shipped) and report["complete"]
    assert report["domains"]["urban"]["metrics"]["ade_m"]["value"] > 0
    assert not (tmp_path / "shipped" / "fold-0" / "stage-0").exists()  # nothing trained
    with pytest.raises(ValueError, match="neither one of"):
        Recipe.from_spec(str(tmp_path / "missing.json"))


def test_the_bootstrap_unit_is_the_recording_group() -> None:
    from citf_core.crossval.report import by_group

    names = np.array(["hw-10_1", "hw-2_1", "hw-10_3"])
    stats = np.array([[1.0, 2.0], [10.0, 20.0], [100.0, 200.0]])
    groups, sums = by_group(names, stats, r"hw-(\d+)_")
    assert groups == ["2", "10"]
    np.testing.assert_array_equal(sums, [[10.0, 20.0], [101.0, 202.0]])


def test_two_runs_compare_paired_on_the_same_windows(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    from citf_core.crossval.compare import compare_runs

    protocol = _protocol(domains)
    for kind in ("cv", "ca", "idm"):
        run_cv(protocol, Recipe(kind, kind), tmp_path / kind)
    same = compare_runs(protocol, tmp_path / "ca", tmp_path / "ca")
    for d in same["domains"].values():
        assert d["ratio_a_to_b"]["ade_m"] == {"value": 1.0, "ci": [1.0, 1.0]}
    worse = compare_runs(protocol, tmp_path / "idm", tmp_path / "ca")["domains"]["highway"]
    ade = worse["ratio_a_to_b"]["ade_m"]
    assert ade["value"] > 1 and ade["ci"][0] <= ade["value"] <= ade["ci"][1]
    partial = tmp_path / "partial"
    run_cv(protocol, Recipe("cv", "cv"), partial, folds=[0])
    with pytest.raises(ValueError, match="fold 1 has no result"):
        compare_runs(protocol, partial, tmp_path / "ca")
    screen = compare_runs(protocol, partial, tmp_path / "ca", folds=[0])
    assert screen["folds"] == [0] and not screen["complete"]
    full_cv = compare_runs(protocol, tmp_path / "cv", tmp_path / "ca", folds=[0])
    assert screen["domains"] == full_cv["domains"]  # the same fold, whichever run it came from
    with pytest.raises(ValueError, match="not one of the protocol"):
        compare_runs(protocol, partial, tmp_path / "ca", folds=[7])


def test_the_final_model_trains_on_every_fold_after_shared_stages(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    from citf_core.crossval.run import train_final

    train = {"epochs": 1, "batch_size": 16, "threads": 1, "model_config": TINY_CITF}
    pretrain = Stage((str(domains["urban"]),), train)  # a samples folder: shared by all folds
    recipe = Recipe("tiny-scene", "citf-scene", (pretrain, Stage(("real",), train)))
    out = tmp_path / "final"
    checkpoint = train_final(_protocol(domains), recipe, out)
    assert checkpoint == out / "final" / "stage-1" / "last.pt" and checkpoint.is_file()
    summary = json.loads((out / "final" / "stage-1" / "summary.json").read_text())
    assert summary["train_folds"] == [0, 1, 2] and summary["val_fold"] is None
    assert summary["init"] == str(out / "shared" / "stage-0" / "last.pt")
    with pytest.raises(ValueError, match="trains nothing"):
        train_final(_protocol(domains), Recipe("cv", "cv"), tmp_path / "cv")


def test_rescore_adds_metrics_to_finished_folds_and_keeps_their_cost(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    from citf_core.crossval.fold import COST_FILE, RESULT_FILE, fold_dir

    protocol, out = _protocol(domains), tmp_path / "cv"
    run_cv(protocol, Recipe("cv", "cv"), out, folds=[0])
    result, cost = fold_dir(out, 0) / RESULT_FILE, fold_dir(out, 0) / COST_FILE
    z = dict(np.load(result))
    old = [i for i, c in enumerate(z["columns"]) if not str(c).startswith("inside_")]
    for key in [k for k in z if k.endswith(("/model", "/reference"))]:
        z[key] = z[key][:, old]
    z["columns"] = z["columns"][old]
    np.savez(result, **z)  # as written before the ellipse metrics existed
    cost.write_text('{"fold": 0, "train_and_load_s": 123.0}\n')
    report = run_cv(protocol, Recipe("cv", "cv"), out, folds=[0])
    assert report["domains"]["highway"]["metrics"]["inside_sigma"]["1"]["value"] is None
    report = run_cv(protocol, Recipe("cv", "cv"), out, folds=[0], rescore=True)
    assert 0.0 <= report["domains"]["highway"]["metrics"]["inside_sigma"]["1"]["value"] <= 1.0
    assert "123.0" in cost.read_text()  # the training time of the fold is kept


def test_a_runs_fold_models_are_scored_again_on_missing_frames(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    train = {"epochs": 1, "batch_size": 16, "threads": 1, "model_config": TINY_CITF}
    protocol, source = _protocol(domains), tmp_path / "source"
    original = run_cv(protocol, Recipe("tiny", "citf", (Stage(("real",), train),)), source, [0])
    reused = Recipe.from_spec(str(source))
    assert reused.name == "tiny" and reused.reuses_run and not reused.trained
    again = run_cv(protocol, reused, tmp_path / "again", folds=[0])
    assert again["domains"] == original["domains"]  # the same models on the same windows
    assert not (fold_dir(tmp_path / "again", 0) / "stage-0").exists()  # nothing trained
    missing = run_cv(protocol, reused, tmp_path / "drop5", folds=[0], drop_frames=5)
    assert missing["drop_frames"] == 5 and again["drop_frames"] == 0
    hw, hw5 = again["domains"]["highway"], missing["domains"]["highway"]
    assert hw5["windows"] == hw["windows"]
    assert hw5["metrics"]["ade_m"]["value"] != hw["metrics"]["ade_m"]["value"]
    # constant-velocity tracks: the refilled history keeps CV exact
    assert hw5["cv_on_same_windows"]["ade_m"] == pytest.approx(0.0, abs=1e-4)
    with pytest.raises(ValueError, match="scored with 5 frames dropped, not 3"):
        run_cv(protocol, reused, tmp_path / "drop5", folds=[0], drop_frames=3)
    with pytest.raises(ValueError, match="fold 1 has no finished model"):
        run_cv(protocol, reused, tmp_path / "fold1", folds=[1])
    with pytest.raises(ValueError, match="highway folds are not this protocol's"):
        run_cv(_protocol(domains, folds=2), reused, tmp_path / "k2", folds=[0])
    with pytest.raises(ValueError, match="drop_frames must be one of"):
        run_cv(protocol, reused, tmp_path / "drop4", folds=[0], drop_frames=4)
    assert not (tmp_path / "fold1").exists() and not (tmp_path / "k2").exists()


def test_a_share_of_the_training_groups_is_drawn_per_fold(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    from citf_core.crossval.data import load_domain, share_of_groups

    highway = load_domain(_protocol(domains).domains[0], 3)  # folds: {1, 2}, {3}, {4}
    every = highway.windows([0, 1], ("mirror",))
    half = highway.windows([0, 1], ("mirror",), share=0.5, seed=0)
    groups = set(highway.group[half])
    assert len(groups) == 2 and groups <= {"1", "2", "3"}  # ceil(0.5 * 3) whole groups
    assert set(half) < set(every)
    assert set(half) == set(every[np.isin(highway.group[every], sorted(groups))])
    assert share_of_groups(["1", "2", "3"], 0.5, 0) == sorted(groups)  # seeded
    assert share_of_groups(["1", "2", "3"], 0.01, 0) != []  # at least one group
    assert share_of_groups(["1", "2", "3"], 1.0, 5) == ["1", "2", "3"]
    train = {"epochs": 1, "batch_size": 16, "threads": 1, "model_config": TINY_CITF}
    counts = {}
    for share in (1.0, 0.25):
        recipe = Recipe("s", "citf", (Stage(("real",), train),), select="last", train_share=share)
        out = tmp_path / str(share)
        run_cv(_protocol(domains), recipe, out, folds=[2])
        summary = json.loads((fold_dir(out, 2) / "stage-0" / "summary.json").read_text())
        counts[share] = summary["train_samples"]
        assert json.loads((out / "recipe.json").read_text())["train_share"] == share
    assert 0 < counts[0.25] < counts[1.0]


def test_a_recipe_file_names_its_share_of_training_data(tmp_path: Path) -> None:
    stages = [{"data": ["real"], "train": {"epochs": 1}}]
    path = tmp_path / "r.json"
    path.write_text(json.dumps({"model": "citf", "stages": stages, "train_share": 0.25}))
    assert Recipe.from_spec(str(path)).train_share == 0.25
    for bad in (0, 1.5, "0.25", True):
        path.write_text(json.dumps({"model": "citf", "stages": stages, "train_share": bad}))
        with pytest.raises(ValueError, match=r"train_share must be in \(0, 1\]"):
            Recipe.from_spec(str(path))


def test_an_ensemble_recipe_scores_its_members_fold_models_combined(
    domains: dict[str, Path], tmp_path: Path
) -> None:
    protocol = _protocol(domains)
    runs = []
    for seed in (0, 1):
        train = {"epochs": 1, "batch_size": 16, "threads": 1, "seed": seed}
        recipe = Recipe("tiny", "citf", (Stage(("real",), {**train, "model_config": TINY_CITF}),))
        runs.append(run_cv(protocol, recipe, tmp_path / f"seed{seed}", folds=[0]))
    a, b = str(tmp_path / "seed0"), str(tmp_path / "seed1")
    path = tmp_path / "ensemble.json"
    path.write_text(json.dumps({"name": "pair", "model": "ensemble", "members": [a, b]}))
    pair = Recipe.from_spec(str(path))
    assert pair.members == (a, b) and not pair.trained and not pair.reuses_run
    report = run_cv(protocol, pair, tmp_path / "pair", folds=[0])
    assert report["recipe"]["members"] == [a, b]
    assert not (fold_dir(tmp_path / "pair", 0) / "stage-0").exists()  # nothing trained
    ade = [r["domains"]["highway"]["metrics"]["ade_m"]["value"] for r in runs]
    mine = report["domains"]["highway"]["metrics"]["ade_m"]["value"]
    assert mine not in ade and mine <= max(ade)  # the mean path errs less than the worse
    same = run_cv(protocol, Recipe("twice", "ensemble", members=(a, a)), tmp_path / "aa", [0])
    for name in ("highway", "urban"):  # a model with itself is that model
        assert same["domains"][name]["metrics"]["ade_m"]["value"] == pytest.approx(
            runs[0]["domains"][name]["metrics"]["ade_m"]["value"], rel=1e-5
        )
    with pytest.raises(ValueError, match="fold 1 has no finished model"):
        run_cv(protocol, pair, tmp_path / "pair1", folds=[1])
    for body, match in (
        ({"model": "ensemble"}, "needs them"),
        ({"model": "ensemble", "members": [a]}, "at least two members"),
        ({"model": "ensemble", "members": [a, str(tmp_path)]}, "not a cross-validation run"),
        ({"model": "cv", "members": [a, b]}, "go with model 'ensemble'"),
        ({"model": "ensemble", "members": a}, "list of run folders"),
    ):
        path.write_text(json.dumps(body))
        with pytest.raises(ValueError, match=match):
            Recipe.from_spec(str(path))
