"""The benchmarks' one way from records to Markdown: every section of ``docs/benchmarks.md`` and
the text of ``docs/home.md``.

Each benchmark returns records: flat dicts, kept as they are in ``docs/benchmarks.json``. Every
table of every report is rendered from records here, and every sentence a report states about
its numbers is computed from the records of the same run; a route is a short id with its
description beside it, and code looks routes up by their ids. The measuring modules declare what
a section states of how they measure (their constants); this module reads them there and
measures nothing.
"""

from __future__ import annotations

import math
import textwrap
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from facing.bench import eyelevel, precision, robot, ros2, threads, variants
from facing.model import pets
from facing.service.perception.landmark_orientation import ELEVATED_CAMERA_M

# --- The primitives ---------------------------------------------------------------------------


def cell(value: Any) -> str:
    return "" if value is None else str(value).replace("|", "\\|").replace("\n", " ")


def table(records: Sequence[Mapping[str, Any]], columns: Sequence[str] | None = None) -> str:
    """The records as one Markdown table: a column per key, in the order the keys first appear."""
    keys = list(columns) if columns is not None else list(dict.fromkeys(k for record in records for k in record))
    lines = ["| " + " | ".join(keys) + " |", "|" + " --- |" * len(keys)]
    lines += ["| " + " | ".join(cell(record.get(k)) for k in keys) + " |" for record in records]
    return "\n".join(lines)


def pairs(values: Mapping[str, Any], key: str, value: str) -> list[dict[str, Any]]:
    """A mapping as records of two columns, for a table of one measure per row."""
    return [{key: k, value: v} for k, v in values.items()]


def made_by(report: Mapping[str, Any], name: str, paragraph: bool = False) -> str:
    """'Made by `command` on date. ' for a table measured on its own (``--only name``), else nothing;
    as a paragraph of its own where a table follows."""
    command, date = report.get(f"{name}_command"), report.get(f"{name}_date")
    if not (command and date):
        return ""
    return f"Made by `{command}` on {date}." + ("\n\n" if paragraph else " ")


def and_list(items: Sequence[str]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    return " and ".join(item for item in (", ".join(items[:-1]), *items[-1:]) if item)


# --- docs/benchmarks.md: the page's head and the targets of issues 4 and 7 ----------------------


def page_head(report: Mapping[str, Any]) -> str:
    """The title, the full run's command and machine, and the targets of issues 4 and 7."""
    m = report["machine"]
    return f"""# Benchmarks

Made by `{report["command"]}` on {report["date"]}: Python {m["python"]}, {m["cpus"]} CPUs ({m["processor"]}),
{m["platform"]}. These machines are shared, so read the numbers as ratios within this run.

{targets_section(report)}"""


def service_targets(report: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Each target of the streaming and benchmark issues beside what this run measured."""
    rest = {(r["what"].split(" ")[0], r["concurrency"]): r for r in report["rest"]}
    served, bare = rest[("POST", 1)], rest[("bare", 1)]
    stream = {s["fps"]: s for s in report["stream"] if s.get("resolution", "640×480") == "640×480"}
    default = report["detection"][0]
    rows = [
        ("REST p50, one client", "≤ 60 ms", f"{served['p50_ms']} ms", served["p50_ms"] <= 60),
        ("REST p99, one client", "≤ 100 ms", f"{served['p99_ms']} ms", served["p99_ms"] <= 100),
        (
            "service overhead over the bare pipeline (p50)",
            "≤ 15 %",
            f"{served['p50_ms'] / bare['p50_ms'] - 1:.1%}",
            served["p50_ms"] / bare["p50_ms"] - 1 <= 0.15,
        ),
        (
            "stream at 7 fps: every frame answered",
            "all",
            f"{stream[7.0]['answered']} of {stream[7.0]['frames_sent']}",
            stream[7.0]["dropped"] == 0,
        ),
        ("stream at 7 fps: p95 age", "≤ 120 ms", f"{stream[7.0]['age_p95_ms']} ms", stream[7.0]["age_p95_ms"] <= 120),
        ("stream at 30 fps: p95 age", "≤ 150 ms", f"{stream[30.0]['age_p95_ms']} ms", stream[30.0]["age_p95_ms"] <= 150),
    ]
    for row in report["stream"]:
        if row.get("resolution", "640×480") != "640×480" and row["fps"] == 7.0:
            rows.append(
                (
                    f"stream at {row['resolution']}, 7 fps: every frame answered, no error",
                    "all",
                    f"{row['answered']} of {row['frames_sent']}, {row['errors']} errors",
                    row["dropped"] == 0 and row["errors"] == 0,
                )
            )
    rows += [
        (f"detection F1, default detector ({default['detector']})", "≥ 0.85", str(default["f1"]), default["f1"] >= 0.85),
    ]
    peer = next((r for r in report.get("orientation", []) if r["method"].startswith("MediaPipe")), None)
    if peer is not None:
        cnn = report["orientation"][0]
        rows.append(
            (
                "CNN per person against MediaPipe's",
                "≥ 50× faster",
                f"{cnn['times faster than MediaPipe']}×",
                cnn["times faster than MediaPipe"] >= 50,
            )
        )
        for measure, better in (("top-1", max), ("within one class", max), ("MAE continuous (°)", min)):
            rows.append(
                (
                    f"CNN's {measure} against MediaPipe's",
                    "equal or better",
                    f"{cnn[measure]} against {peer[measure]}",
                    better(cnn[measure], peer[measure]) == cnn[measure],
                )
            )
    if "memory" in report:
        slope = report["memory"]["slope_after_warm_up_mib_per_min"]
        rows.append(("server memory over the long stream", "flat", f"{slope:+.2f} MiB/min after warm-up", abs(slope) < 1.0))
    return [{"target": t, "wanted": w, "measured": m, "met": "yes" if ok else "**no**"} for t, w, m, ok in rows]


def targets_section(report: Mapping[str, Any]) -> str:
    if not all(report.get(key) for key in ("rest", "stream", "detection")):
        return ""
    return f"""## Against the targets (issues 4 and 7)

{table(service_targets(report))}

"""


# --- One function per benchmark's section, in the page's order ------------------------------


def classifier_section(report: Mapping[str, Any]) -> str:
    if not report.get("classifier"):
        return ""
    mirror = ", test-time mirroring inside" if report.get("model", {}).get("test_time_mirror", True) else ""
    return f"""## The orientation net in ONNX Runtime (bundled model{mirror}, one thread, random crops)

{made_by(report, "classifier", paragraph=True)}{table(report["classifier"])}

"""


def orientation_section(report: Mapping[str, Any]) -> str:
    if not report.get("orientation"):
        return ""
    return f"""## Orientation on the PETS val persons ({", ".join(map(str, pets.VAL_PERSONS))}), side by side

{made_by(report, "orientation", paragraph=True)}{table(report["orientation"])}

"""


def pct(value: float | None) -> str:
    return "–" if value is None else f"{100 * value:.1f} %"


def variants_route_rows(routes: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for name, b in routes.items():
        bands = b["height_bands"]
        rows.append(
            {
                "route": name,
                "top-1": pct(b["top1"]),
                "within one": pct(b["within_one_class"]),
                "balanced": pct(b["balanced_accuracy"]),
                "MAE": f"{b['mae_deg']}°",
                "sure": pct(b["top1_sure"]),
                "unsure": pct(b["top1_unsure"]),
                "v1": pct(b["top1_v1"]),
                "v2": pct(b["top1_v2"]),
                **{f"{band} ({bands[band]['persons']})": pct(bands[band]["top1"]) for band in bands},
                "front–back swaps": b["front_back_swaps"],
            }
        )
    return rows


def variants_targets(report: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Issue 24's targets beside the default route's numbers."""
    served = report["routes"][variants.SERVED]
    small = served["height_bands"][variants.HEIGHT_BANDS[0][2]]["top1"]
    big_sources = {name: v for name, v in served["per_source"].items() if v["persons"] >= 10}
    worst = min(big_sources.items(), key=lambda item: item[1]["top1"])
    loso = report["question_a"]["loso_top1"], report["question_b"]["loso_top1"]
    gap = served["top1"] - min(loso)
    checks: list[tuple[str, str, str, bool | None]] = [
        ("top-1", f"≥ {pct(variants.TARGETS['top1'])}", pct(served["top1"]), served["top1"] >= variants.TARGETS["top1"]),
        (
            "within one class",
            f"≥ {pct(variants.TARGETS['within_one_class'])}",
            pct(served["within_one_class"]),
            served["within_one_class"] >= variants.TARGETS["within_one_class"],
        ),
        (
            "balanced accuracy",
            f"≥ {pct(variants.TARGETS['balanced_accuracy'])}",
            pct(served["balanced_accuracy"]),
            served["balanced_accuracy"] >= variants.TARGETS["balanced_accuracy"],
        ),
        ("MAE", f"≤ {variants.TARGETS['mae_deg']:g}°", f"{served['mae_deg']}°", served["mae_deg"] <= variants.TARGETS["mae_deg"]),
        (
            "top-1, labels marked sure",
            f"≥ {pct(variants.TARGETS['top1_sure'])}",
            pct(served["top1_sure"]),
            served["top1_sure"] >= variants.TARGETS["top1_sure"],
        ),
        (
            "top-1, people ≤ 119 px",
            f"≥ {pct(variants.TARGETS['small_top1'])}",
            pct(small),
            small is not None and small >= variants.TARGETS["small_top1"],
        ),
        (
            "every source with 10 or more people",
            f"≥ {pct(variants.TARGETS['source_top1'])}",
            f"lowest {pct(worst[1]['top1'])} ({worst[0]}, {worst[1]['persons']})",
            worst[1]["top1"] >= variants.TARGETS["source_top1"],
        ),
        (
            "leave-one-source-out against the full set",
            f"within {100 * variants.TARGETS['loso_gap']:.0f} points",
            f"{pct(min(loso))} against {pct(served['top1'])}",
            gap <= variants.TARGETS["loso_gap"] + 1e-9,
        ),
    ]
    peer = report["routes"].get(variants.MEDIAPIPE_SHOULDERS), report["routes"].get(variants.MEDIAPIPE_JOINTS)
    if all(peer):
        best = max(p["top1_v2"] for p in peer if p)
        lead = served["top1_v2"] - best
        checks.append(
            (
                "v2 alone: ahead of MediaPipe heavy (its better rule)",
                f"by ≥ {100 * variants.TARGETS['v2_lead_over_mediapipe']:.0f} points",
                f"{pct(served['top1_v2'])} against {pct(best)}",
                lead >= variants.TARGETS["v2_lead_over_mediapipe"],
            )
        )
    else:
        checks.append(("v2 alone: ahead of MediaPipe heavy", "by ≥ 10 points", "not measured (no --mediapipe-python)", None))
    return [{"target": t, "wanted": w, "measured": m, "met": "–" if ok is None else "yes" if ok else "**no**"} for t, w, m, ok in checks]


def variants_section(report: Mapping[str, Any]) -> str:
    """The section of ``docs/benchmarks.md``, or nothing where the report has no variants."""
    found = report.get("variants")
    if not found:
        return ""
    made = made_by(report, "variants")
    sources_n = found["sources"]
    routes = found["routes"]
    served = routes[variants.SERVED]
    peer = routes.get(variants.MEDIAPIPE_SHOULDERS)
    sources = [
        {
            "source": name,
            "persons": v["persons"],
            "the default route": pct(v["top1"]),
            **({"MediaPipe heavy, shoulder line": pct(peer["per_source"][name]["top1"])} if peer else {}),
        }
        for name, v in served["per_source"].items()
    ]
    classes = [
        {"route": name, **{str(k): pct(r) for k, r in enumerate(routes[name]["recall_per_class"])}}
        for name in (variants.SERVED, variants.MEDIAPIPE_SHOULDERS)
        if name in routes
    ]
    deciles = [
        {"decile": k + 1, "persons": d["persons"], "mean confidence": round(d["confidence"], 3), "top-1": pct(d["top1"])}
        for k, d in enumerate(served.get("calibration", []))
    ]
    choices = [
        {
            "question": q,
            f"chosen on all {sources_n} sources": found[key]["chosen"],
            "its top-1": pct(found[key]["chosen_top1"]),
            "leave-one-source-out top-1": pct(found[key]["loso_top1"]),
            "folds that chose it": f"{found[key]['folds_choosing_it']} of {found[key]['folds']}",
        }
        for q, key in (
            ("A: where the net counts", "question_a"),
            ("B: looks through the landmark model", "question_b"),
            ("D: a side-view correction fitted on PETS train", "question_d"),
            ("E: a head over more landmark cues (rendered people and PETS train)", "question_e"),
            ("F: BlazePose full (F1), heavy (F2) or both (F3)", "question_f"),
            ("G: the face turns a back into a front (G2), and the converse (G3)", "question_g"),
        )
        if key in found
    ]
    pets_rows = [
        {"rule": rule, "top-1": pct(v["top1"]), "within one": pct(v["within_one_class"])}
        for rule, v in found["pets_val"].items()
        if rule != "persons"
    ]
    ms = found["ms_per_person"]
    return f"""## Orientation on the whole eye-level dev set: the default route, the declared variants, MediaPipe

{made}All {found["persons"]} persons of `../shared/data/eyelevel-dev` (v1: its first {variants.V1_PERSONS}; v2: the rest) from
{found["sources"]} sources, labelled boxes given. The set is measure-only; the variants and the rule choosing
between them were declared in [`docs/variants.md`](variants.md) before this ran. The default route's row is the
served path itself (`analyse_frame`); A1–A3 are the fusion's rules for where the net counts, B1–B3 one pass,
the mirror test and the refined pass (landmark milliseconds per person: {ms["B1"]}, {ms["B2"]}, {ms["B3"]}).
A person without an answer is wrong; MAE is over the persons answered. Height bands by the box's height.

{table(variants_route_rows(routes))}

The choices, each with its leave-one-source-out figure (chosen on {sources_n - 1} sources, scored on the one left out):

{table(choices)}

Question A's rules on the PETS val persons ({found["pets_val"]["persons"]} labelled boxes, PETS's camera model given), where
the net was trained: the served rule keeps A1 there, for a camera model {ELEVATED_CAMERA_M:g} m up or higher.

{table(pets_rows)}

Per source (top-1):

{table(sources)}

Recall per class:

{table(classes)}

Calibration of the default route: persons in ten equal groups by the largest probability it states.

{table(deciles)}

Against issue 24's targets (the whole dev set, labelled boxes, default settings):

{table(variants_targets(found))}

"""


def eyelevel_targets(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The issue's targets beside each judged fused route (and MediaPipe heavy's best top-1, by
    either rule, where it ran)."""
    heavy = max((r for r in rows if eyelevel.is_peer(r["route"], "heavy")), key=lambda r: r["top-1 (all)"], default=None)
    found = []
    for fused in (r for r in rows if r["route"] in eyelevel.JUDGED_ROUTES):
        checks = [
            ("top-1 (all)", f"≥ {eyelevel.TARGET_TOP1:.0%}", fused["top-1 (all)"], fused["top-1 (all)"] >= eyelevel.TARGET_TOP1),
            (
                "within one class (all)",
                f"≥ {eyelevel.TARGET_WITHIN_ONE:.0%}",
                fused["within one class (all)"],
                fused["within one class (all)"] >= eyelevel.TARGET_WITHIN_ONE,
            ),
            (
                "MAE continuous",
                f"≤ {eyelevel.TARGET_MAE_DEG:g}°",
                f"{fused['MAE continuous (°, answered)']}°",
                fused["MAE continuous (°, answered)"] <= eyelevel.TARGET_MAE_DEG,
            ),
        ]
        if heavy is not None:
            rule = "shoulder line" if heavy["route"].endswith("-shoulders") else "joints rule"
            checks.append(
                (
                    "top-1 (all) against MediaPipe heavy's (its better rule)",
                    "above",
                    f"{fused['top-1 (all)']} against {heavy['top-1 (all)']} ({rule})",
                    fused["top-1 (all)"] > heavy["top-1 (all)"],
                )
            )
        else:
            checks.append(("top-1 (all) against MediaPipe heavy's", "above", "not measured (no --mediapipe-python)", None))
        for measure, wanted, measured, met in checks:
            found.append(
                {
                    "route": fused["route"],
                    "target": measure,
                    "wanted": wanted,
                    "measured": measured,
                    "met": "–" if met is None else "yes" if met else "**no**",
                }
            )
    return found


def eyelevel_conclusions(notes: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> str:
    """The prose under the table, from the measured numbers."""
    chosen = next((r for r in rows if r["route"] == notes["route"]), None)
    if chosen is None:
        return ""
    confusions = ", ".join(f"{c['label']} read as {c['read_as']} ({c['persons']})" for c in notes["confusions"])
    thin = [(k, n) for k, n in enumerate(notes["class_persons"]) if 0 < n < 10]
    thin_classes = and_list([f"{k} ({n} persons)" for k, n in thin])
    thin_points = and_list([f"{100 / n:.0f}" for _, n in thin])
    label_precision = f"{notes['label_precision_deg']:g}°"
    most = max(notes["class_persons"])
    largest = notes["class_persons"].index(most)
    unsure_share = notes["unsure"] / max(1, notes["persons"])
    sentences = [
        f"The chosen route is `{notes['route']}`: top-1 {chosen['top-1 (all)']:.3f}, within one class"
        f" {chosen['within one class (all)']:.3f} and continuous MAE {chosen['MAE continuous (°, answered)']}° over all"
        f" {notes['persons']} persons.",
        f"With no camera model the view is taken to be eye level, where the 32 × 32 net is near chance at every size, so its"
        f" probabilities are left out wherever the landmarks answer ({notes['net_left_out']} of the {notes['persons']} persons;"
        f" `landmark_orientation.py`, `docs/variants.md`).",
        f"Over the {notes['sure']} `sure` labels its top-1 is {notes['top1_sure']:.3f}, over the {notes['unsure']} `unsure`"
        f" ones {notes['top1_unsure']:.3f}.",
        f"What limits the targets is the labels as much as the route: {notes['unsure']} of {notes['persons']} persons"
        f" ({unsure_share:.0%}) are labelled unsure, θ is judged by eye to about {label_precision} (the set's README), so part of"
        f" every continuous error is the label's own, and {notes['near_boundary']} labels lie within {label_precision} of a class"
        f" boundary, where either class is a fair reading.",
        f"Of the route's {notes['errors']} top-1 errors, {notes['errors_one_class']} are one class off"
        f" ({notes['errors_one_class_near_boundary']} of them on a label near a boundary), {notes['errors_front_back']} are"
        f" front–back swaps, and {notes['errors_unsure']} are on unsure labels.",
        f"Its commonest confusions (label read as class, persons) are {confusions}"
        + (
            f"; in the thin classes {thin_classes} one person is {thin_points} points of recall, and the balanced accuracy"
            f" weighs each such class as much as class {largest}'s {most} persons."
            if thin
            else "."
        ),
    ]
    return textwrap.fill(" ".join(sentences), width=110, break_long_words=False, break_on_hyphens=False) + "\n\n"


def eyelevel_section(report: Mapping[str, Any]) -> str:
    """The section of ``docs/benchmarks.md``, or nothing where the report has no eye-level rows."""
    rows = report.get("eyelevel")
    notes = report.get("eyelevel_notes")
    if not rows or not notes:
        return ""
    made = made_by(report, "eyelevel")
    peers = any(eyelevel.is_peer(r["route"]) for r in rows)
    persons = notes["persons"]
    images = f" in {notes['images']} images"
    sure = f"the {notes['sure']} persons"
    counts = notes["class_persons"]
    class_text = f"The classes hold {and_list([str(n) for n in counts])} persons: read the thin diagonal ones as noisy. " if counts else ""
    return f"""## Orientation on the eye-level dev set ({persons} persons{images}, labelled boxes given)

{made}Real people near eye level, large in the frame (`../shared/data/eyelevel-dev`, for measuring
only; nothing is fitted to it). Every route gets the labelled boxes; the fused routes are the
served path itself (`analyse_frame` on each image with its boxes and landmarks for all of them).
Top-1, within one class, balanced accuracy (the mean of the eight per-class recalls) and the
recalls count **all {persons} persons**, a person without an answer as wrong; the continuous angle's
mean error is over the persons answered; `top-1 (sure labels)` is top-1 over {sure}
labelled `sure`, again all of them. {class_text}Milliseconds per person on one thread, a route's time over the
whole set over its persons: the net cuts and classifies an image's persons in one batch (median of
{eyelevel.NET_PASSES} passes over the set); a served route's time is that of its `analyse_frame` calls (the net,
the landmarks and the fusion), plus MoveNet's where it weighs the keypoints in.{"" if peers else " MediaPipe Pose is left out: run with `--mediapipe-python` to add it."}

{table(rows)}

{eyelevel_conclusions(notes, rows)}Against the eye-level issue's targets (the chosen route first):

{table(eyelevel_targets(rows))}

{eyelevel_breakdown(report)}"""


def eyelevel_breakdown(report: Mapping[str, Any]) -> str:
    rows = report.get("eyelevel_breakdown")
    if not rows:
        return ""
    return f"""The served route beside itself with the learned head pooled in (`--landmarks.head true`), top-1 by the
label's class, the person's height and source (the head measured once, after it was chosen on the training set):

{table(rows)}

"""


def robot_pets_val(rows: Sequence[Mapping[str, Any]] | None, view: Mapping[str, Any] | None) -> str:
    if not rows or not view:
        return ""
    return f"""
The PETS val persons ({", ".join(map(str, pets.VAL_PERSONS))}; {view["boxes"]} labelled boxes) without boxes: found where a detection overlaps
the labelled box at IoU ≥ {robot.PETS_IOU}; top-1 read as eye level (no camera model) and with PETS's camera
model given (from its calibration: {view["height_m"]:g} m up, {view["pitch_deg"]:g}° down), over the persons found and over all of them.

{table(rows)}
"""


def robot_section(report: Mapping[str, Any]) -> str:
    """The section of ``docs/benchmarks.md``, or nothing where the report has no robot rows."""
    found = report.get("robot")
    if not found:
        return ""
    preset = next(r for r in found["detection"] if r["settings"] == robot.PRESET_ROW)
    rest, stream = found["latency"][:2]  # the default's own server
    sent, answered = stream["answered"].split(" of ")[::-1]
    met = {
        "finds ≥ 90 % of the dev set's people": preset["dev_recall"] >= 0.9,
        "precision ≥ 0.9 on PETS": preset["pets_precision"] >= 0.9,
        "/v1/frames with three people ≤ 100 ms p50": rest["p50_ms"] <= 100,
        "a 7 fps stream of three people answers every frame with p95 age ≤ 150 ms": stream["age_p95_ms"] <= 150 and sent == answered,
    }
    verdicts = "; ".join(f"{what}: {'met' if ok else 'not met'}" for what, ok in met.items())
    made = made_by(report, "robot")
    return f"""## The default route at eye level: no boxes given

{made}The server finds the people itself. On the eye-level dev set a labelled person is found where
one detection overlaps their box at IoU ≥ {robot.EYELEVEL_IOU} (one to one; the set's boxes are not exhaustive, so
precision comes from PETS09-S2L1's exhaustive ground truth, every {robot.PETS_FRAME_STEP}th frame, IoU ≥ 0.5); the
orientation columns are over the people found, through the served path, and `top1_of_all` counts the
people not found as wrong. Milliseconds per image on one thread (dev images up to 1280 px; the
detector shrinks none of them below its own input).

{table(found["detection"])}
{robot_pets_val(found.get("pets_val"), found.get("pets_view"))}
On a real server, side by side, with the dev set's {found["three_person_images"]} three-person images letterboxed to 640×480:

{table(found["latency"])}

Issue 24's targets for the default route: {verdicts}.

"""


def detection_section(report: Mapping[str, Any]) -> str:
    if not report.get("detection"):
        return ""
    frames = "all" if report["every"] == 1 else f"every {report['every']}th frame,"
    return f"""## Person detection on PETS09-S2L1 ({frames} {report["frames"]} frames, IoU ≥ 0.5 against all ground-truth boxes)

{made_by(report, "detection", paragraph=True)}{table(report["detection"])}

"""


def rest_section(report: Mapping[str, Any]) -> str:
    if not report.get("rest"):
        return ""
    route = report.get("rest_route", "the default settings of the run (HOG and the net alone until 2026-12-21)")
    return f"""## REST: a 640×480 JPEG of vtest.avi with several people, {route}

{made_by(report, "rest", paragraph=True)}{table(report["rest"])}

"""


def stream_note(rows: Sequence[Mapping[str, Any]]) -> str:
    """What this run's stream table shows of strips, from its rows."""
    stripped = [f"{r['resolution']} at {r['fps']:g} fps ({r['strips_share']:.0%} of answers)" for r in rows if r.get("strips_share")]
    if not stripped:
        return "No stream in this run needed strips: every frame was detected whole or carried by its tracks."
    return (
        "Where a whole frame's detection costs more than half the budget, the stream detects in strips and carries the"
        f" tracks elsewhere on their predicted boxes; in this run it did so at {and_list(stripped)}."
    )


def pace_section(report: Mapping[str, Any]) -> str:
    rows, targets = report.get("pace"), report.get("pace_targets")
    if not rows or not targets:
        return ""
    return f"""## Keeping up with a camera: the default stream beside the paper's route (issue 39)

{made_by(report, "pace")}Real servers side by side in one run: the default (its stream's two stages at once: the
next frame decoded and detected while the one before reads its landmarks), the default one frame at
a time (`--stream.pipeline false`, the stream before issue 39), where the run has it the default
taking its next frame late (`--stream.handoff late`, P2 in `docs/variants.md`), and `--preset paper`. One client's
`POST /v1/frames` of PETS frames, interleaved server by server; then on each server in turn a stream
of 150 consecutive vtest.avi frames at 768 × 576 (six people a frame) at each rate.

{table(rows)}

Against issue 39's targets:

{table(targets)}

"""


def rereading_section(report: Mapping[str, Any]) -> str:
    rows, notes = report.get("rereading"), report.get("rereading_notes")
    if not rows or not notes:
        return ""
    return f"""## Which people a stream's frame reads landmarks for (issue 39's R0–R2)

{made_by(report, "rereading")}All {notes["frames"]} PETS frames as one stream at 7 fps through `StreamFrames` in process, every
frame detected whole, no camera model: R0 reads everyone every frame, R1 and R2 {notes["share"]} a frame (in
turn, or the most due first, `Tracker.due_order`). Top-1 and within one class of the track's smoothed
θ, frame by frame, on the labelled boxes the stream's boxes match (IoU ≥ 0.5); MOTA and IDF1 over
every person. By the rule declared in `docs/variants.md` (R2 if its train top-1 is above R1's) the
stream order served is **{notes["chosen"]}**; the val columns were measured once, after the choice.

{table(rows)}

"""


def lighter_section(report: Mapping[str, Any]) -> str:
    notes = report.get("lighter_notes")
    if not notes or not report.get("lighter_s_fit"):
        return ""
    share = "n/a" if notes["time share"] is None else f"{notes['time share']:.2f}×"
    text = f"""## A cheaper detection and a lighter landmark model (issue 39's S and L)

{made_by(report, "lighter")}**S**, CenterNet at a smaller input while the tracked people are tall: each eye-level training
image stands for a stream whose tracks are its labelled people; recall (a box at IoU ≥ 0.5) and the
detector's milliseconds an image (best of two runs) with every image at 512, at one smaller side,
and under S1's rule for each H_S. Fitted H_S: **{notes["H_S"] or "none"}** (none: no H_S keeps recall within
half a point of 512's); its time against 512's: {share}; S1 kept by the declared rule: **{"yes" if notes["kept"] else "no"}**.

{table(report["lighter_s_fit"])}

"""
    if report.get("lighter_s_dev"):
        text += "Measured once with the fitted H_S, the eye-level dev set:\n\n"
        text += table([{"variant": name, **row} for name, row in report["lighter_s_dev"].items()]) + "\n\n"
    fit = notes.get("L")
    if not fit:
        return text + "BlazePose lite was not given (`--lite-landmark-model`), so L was not measured.\n\n"
    text += f"""**L**, BlazePose lite for people shorter than H_L: the fused top-1 of the training persons (the
eye-level training set and the PETS train persons, labelled boxes) shorter than each H_L, read with
full and with lite. Fitted H_L: **{fit["H_L"] or "none"}** (none: lite is more than half a point below
full under every H_L); lite costs {fit["lite ms"]:.1f} against full's {fit["full ms"]:.1f} ms a person
({fit["time share"]:.2f}×); L1 kept by the declared rule: **{"yes" if fit["kept"] else "no"}**.

{table(report["lighter_l_fit"])}

"""
    measured = report.get("lighter_l_measured") or {}
    if measured:
        text += "Measured once with the fitted H_L:\n\n"
        text += table([{"set": name, "variant": v, **row} for name, by in measured.items() for v, row in by.items()]) + "\n\n"
    return text


def stream_section(report: Mapping[str, Any]) -> str:
    if not report.get("stream"):
        return ""
    return f"""## Stream: vtest.avi frames replayed over the WebSocket (JPEG at each size, default settings)

{made_by(report, "stream")}{stream_note(report["stream"])} `rate_limited` counts frames
refused above the stream's rate limit; `errors` counts every other error answer.

{table(report["stream"])}

"""


def machine_of(report: Mapping[str, Any], name: str) -> str:
    """' (Python 3.11.2, 2 CPUs, x86_64)' for a table measured on its own, the machine it records."""
    m = report.get(f"{name}_machine")
    return f" (Python {m['python']}, {m['cpus']} CPUs, {m['processor']})" if m else ""


def ros2_note(ratios: Sequence[Mapping[str, Any]]) -> str:
    """What this run's ratios say, from its records."""
    said = [
        f"at {r['fps']:g} fps the node's median latency is {r['latency_p50 ROS 2 / WebSocket']}× the stream's,"
        f" its answered share {r['answered_share ROS 2 / WebSocket']}× the stream's"
        for r in ratios
    ]
    return f"In this run, {'; '.join(said)}." if said else ""


ROS2_COLUMNS = (
    "transport", "fps", "frames_sent", "answered", "answered_share", "latency_p50_ms", "latency_p95_ms", "server_age_p50_ms",
    "persons_per_answer", "placed_share", "dropped", "errors", "node_received", "node_answered", "node_replaced", "node_failed",
)  # fmt: skip


def ros2_section(report: Mapping[str, Any]) -> str:
    """The live ROS 2 node beside the WebSocket stream, where this report has them."""
    if not report.get("ros2"):
        return ""
    rows = report["ros2"]
    made = made_by(report, "ros2").removesuffix(". ")
    made = f"{made}{machine_of(report, 'ros2')}. " if made else ""
    lines = and_list([f"`{r['node_log']}` ({r['fps']:g} fps)" for r in rows if r.get("node_log")])
    return f"""## ROS 2: the live node beside the WebSocket stream (640×480 JPEGs of vtest.avi, default settings)

{made}The stream benchmark's first {report["ros2_frames"]} frames at 640×480, as the same JPEGs, sent at each rate for
{report["ros2_seconds"]:g} s: as `sensor_msgs/CompressedImage` (with its `CameraInfo`, and the camera's mount on
`/tf_static`, so that people get positions) to `python -m facing.service.robots.ros2` over Cyclone DDS on
loopback, and over `WS /v1/stream` to a real server (`python -m facing.service`), rate by rate, each
with the stream's default budget and warmed up on {ros2.WARM_UP} frames. `latency` is taken by the sender on one
clock, from the frame's send to its answer's arrival: for ROS 2 from right before the image's `write` to
the arrival of the `/facing/persons` answer with the image's stamp at the bench's subscriber; for the
WebSocket from right before the frame's header and JPEG are sent to the client's read of its result.
`server_age_p50_ms` is the server's own `age_ms`, from the frame's arrival at the server to its answer,
so without the transit either way. `placed_share` is the share of the persons given a floor pose
(the stream is given the same camera in its config message, so both place everyone: the same work). `answered_share` is answers over frames sent; `node_*` are the node's
own counts as it logs them at SIGINT, less the warm-up frames: `node_replaced` counts the frames a newer one
replaced before their turn (the latest frame wins, as the stream's `dropped`), and a frame lost on the
way (images are best effort) is never received. A latency ratio below 1 means the node answered sooner
than the stream; an answered-share ratio below 1 means it skipped more frames (each answers the latest
frame when it is free, so at a rate above what it answers the rest are replaced, or dropped).
The node detects the next frame while it reads the one before, as the stream does; the row
`one frame at a time` is the same node with `FACING_STREAM__PIPELINE=false`, in the same run.
{ros2_note(report.get("ros2_ratios", []))}

{table(rows, [c for c in ROS2_COLUMNS if any(c in r for r in rows)])}

{table(report.get("ros2_ratios", []))}

The nodes' own lines: {lines}.

"""


def bag_section(report: Mapping[str, Any]) -> str:
    """The bag command's speed beside the stream's, where this report has it."""
    if not report.get("bag"):
        return ""
    stream = next((r for r in report.get("stream", []) if r.get("resolution") == "768×576" and r.get("fps") == 30.0), None)
    beside = (
        f" In the stream table's run, the stream at 768×576 sent at 30 fps answered {stream['answered']} of {stream['frames_sent']} frames."
        if stream
        else ""
    )
    return f"""## ROS bags: the bag command's frames per second, beside the stream's

{made_by(report, "bag")}`bag` rows: `python -m facing.service.robots.bag` on bags of vtest.avi frames, in process, every
frame detected whole and every person given landmarks (a bag is not read against the clock).
`stream` rows: the same frames through a real server's `WS /v1/stream`, each sent once the one
before is answered.{beside}

{table(report["bag"])}

"""


def rest_of_providers(report: Mapping[str, Any]) -> str:
    if not report.get("providers_rest"):
        return ""
    return f"""
On real servers, the CPU build's and the OpenVINO build's side by side, requests interleaved:

{table(report["providers_rest"])}
"""


def providers_section(report: Mapping[str, Any]) -> str:
    """Execution providers side by side."""
    if not report.get("providers"):
        return ""
    return f"""## Execution providers: the default route on each

{made_by(report, "providers")}The default route (CenterNet, the net, landmarks for everyone) over 40 vtest.avi frames at
640 × 480, each provider in one process with its ONNX Runtime build, interleaved frame by frame;
`same_people`, `same_class` and `theta_shift` compare each provider's answers with the CPU
provider's of the same build (`python -m facing.bench.providers`). No NVIDIA GPU was at hand:
the cuda and tensorrt providers are untested here.

{table(report["providers"])}
{rest_of_providers(report)}
"""


def threads_section(report: Mapping[str, Any]) -> str:
    """The threads tables of ``report``, where it has them."""
    if not report.get("threads_serving"):
        return ""
    chosen = next(v["variant"] for v in report["threads_verdicts"] if v["chosen"])
    return f"""## Threads per network call: one, or one per core

{made_by(report, "threads")}Variants as `bench/facing/bench/threads.py` declares them, each a real server with the
default route, measured side by side: one client's requests interleaved server by server, then
{threads.LOAD[0]} clients at once on each in turn ({threads.LOAD[1] / 2:g} s a turn, two turns each), then a {threads.STREAM[0]:g} fps stream on each:

{table(report["threads_serving"])}

The robot bench's accuracy rows under each variant's threads, in process:

{table(report["threads_accuracy"])}

A variant may be chosen where every gated figure is within {precision.GATE_POINTS} points of `{threads.REFERENCE}`'s and four
clients get at least {round(threads.THROUGHPUT_KEPT * 100)} % of its answers a second; of those, the fastest for one client. Chosen: `{chosen}`.

{table(report["threads_verdicts"])}
"""


def precision_section(report: Mapping[str, Any]) -> str:
    """The precision tables of ``report``, where it has them."""
    if not report.get("precision_speed"):
        return ""
    calibration = report["precision_calibration"]
    bundled = [f"{v['network']} {v['variant']}" for v in report["precision_verdicts"] if v["bundle"]]
    decision = (
        f"By these gates these variants are bundled: {and_list(bundled)}."
        if bundled
        else "By these gates no variant is bundled: the float32 models stay."
    )
    return f"""## Lower precision: fp16 and int8 variants, their speed and the route's accuracy

{made_by(report, "precision")}Variants as `bench/facing/bench/precision.py` declares them: `fp16` computes in float16;
`int8` is ONNX Runtime's static QDQ quantization, `int8-conv` the same of the convolutions and
matrix products alone, the heads left float32; both calibrated on the inputs the default route gave
each network over {calibration["detector"]} PETS train frames with every other person painted out
({calibration["landmarks"]} landmark regions, {calibration["orientation"]} batches of net crops,
synthetic renders among them), never the dev set or the PETS val persons. Milliseconds per call
with the server's session options, at batch 1 and at a frame's batch of {precision.FRAME_BATCH}:

{table(report["precision_speed"])}

The robot bench's rows (dev set found and top-1, PETS detection every {robot.PETS_FRAME_STEP}th frame, PETS val
top-1 of the persons found as eye level and with the camera given) with each variant that is at
least {round((precision.FASTER - 1) * 100)} % faster at batch 1 swapped in alone:

{table(report["precision_accuracy"])}

Per network and variant: faster per call, the route with it faster per dev-set image (both by at
least {round((precision.FASTER - 1) * 100)} %), and every gated figure within {precision.GATE_POINTS} points of the float32 route's
({", ".join(f"`{k}`" for k in precision.GATED)}); of those that pass, the fastest is bundled. {decision}

{table(report["precision_verdicts"])}

"""


def tracking_section(report: Mapping[str, Any]) -> str:
    if not report.get("tracking"):
        return ""
    return f"""## Tracking: all {report["tracking_frames"]} frames as a stream that detects on each, in process

{made_by(report, "tracking", paragraph=True)}Track identity against every ground-truth person (`motmetrics`, IoU ≥ 0.5):

{table([report["tracking"]["identity"]])}

Orientation of the tracked val persons (3, 11, 19) against their labels. The PETS labels themselves
come from the walking direction on the ground plane, so the fused row measures the tracker's
heading against the ground truth's heading, not the classifier; the single-frame row is the
honest measure of the net.

{table(report["tracking"]["orientation"])}

"""


def memory_section(report: Mapping[str, Any]) -> str:
    if not report.get("memory"):
        return ""
    return f"""## Memory of the server over a long stream (7 fps, 640×480 JPEG; samples every 5 s)

{made_by(report, "memory", paragraph=True)}{table([report["memory"]])}
"""


def soak_section(report: Mapping[str, Any]) -> str:
    if not report.get("soak"):
        return ""
    soak = report["soak"]
    # The blank line first: the memory section before it ends on its table's last row.
    return f"""
## Soak: {soak["clients"]}, for {soak["minutes"]:g} minutes

Where the streams send more frames than the cores analyse, some are dropped (the latest wins): a drop
is not an error. `/healthz` is probed four times a second from a process of its own, each on a new
connection (`bench/probe.py`); the server's RSS is sampled every 5 s. {made_by(report, "soak").rstrip()}

{table([soak])}
"""


def eyelevel_train_section(report: Mapping[str, Any]) -> str:
    rows, notes = report.get("eyelevel_train"), report.get("eyelevel_train_notes")
    if not rows or not notes:
        return ""
    counts = and_list([str(n) for n in notes["class_persons"]])
    return f"""## Orientation on the eye-level training set ({notes["persons"]} persons in {notes["images"]} images from {notes["sources"]} sources, labelled boxes given)

{made_by(report, "eyelevel_train")}The set a learned head is trained, fitted and chosen on (`../shared/data/eyelevel-train`,
leave-one-source-out; issue 37). It leans to side and back views: the classes hold {counts} persons.
Nothing here is fitted, so these are also the routes' leave-one-source-out figures: the baseline a
head must beat. Measured as the dev set's table is (the served route is `analyse_frame` on each image
with its boxes, landmarks for all).

{table(rows)}

The served route's lowest sources of ten persons or more:

{table(notes["worst_sources"])}

"""


def folds_s(notes: Mapping[str, Any]) -> str:
    if "folds_s" not in notes:  # the first runs timed H1 alone
        return f"{notes['h1_folds_s']:g} s for H1's folds"
    workers = notes.get("fold_workers", 1)
    return ", ".join(f"{route}'s folds {s:g} s" for route, s in notes["folds_s"].items()) + f", {workers} at a time"


def heads_section(report: Mapping[str, Any]) -> str:
    rows, notes = report.get("heads"), report.get("heads_notes")
    if not rows or not notes:
        return ""
    return f"""## Learned heads on the eye-level training set, leave one source out ({notes["persons"]} persons, {notes["sources"]} sources)

{made_by(report, "heads")}Issue 37's variants as `docs/variants.md` declares them: each head is trained once per source
on every other source and answers for the people of the one left out ({folds_s(notes)}). Each
`served×H w` row pools the served route's probabilities with the head's log-linearly, the head weighing w.
The served route is fitted on none of them, so its row is its plain figure. The dev set is not used.

{table(rows)}

{head_choice(notes)}"""


def head_choice(notes: Mapping[str, Any]) -> str:
    if "chosen" not in notes:
        return ""
    if notes["chosen"] is None:
        return "By the declared rule (`heads.chosen_route`) no head or pool beats the served route: none is served.\n\n"
    return f"By the declared rule (`heads.chosen_route`: top-1, within half a point the better within-one, then the cheaper; and it must beat the served route by the same comparison) the one to serve is **{notes['chosen']}**.\n\n"


def heads_prior_section(report: Mapping[str, Any]) -> str:
    rows, notes = report.get("heads_prior"), report.get("heads_prior_notes")
    if not rows or not notes:
        return ""
    chosen = notes["chosen"]
    choice = (
        "By the second round's rule (`heads.chosen_route` on balanced top-1) neither H1w nor a pool beats the served route: none is served."
        if chosen is None
        else f"By the second round's rule (`heads.chosen_route` on balanced top-1: within half a point the better within-one, then the cheaper; and it must beat the served route) the one to serve is **{chosen}**."
    )
    return f"""## The second round: a head with a uniform class prior ({notes["persons"]} persons, {notes["sources"]} sources)

{made_by(report, "heads_prior")}The first round's head lost the dev set's front views: the training set leans to side and back
views by design, and a head trained on it learns that lean. H1w (declared in `docs/variants.md`
before it was measured) is H1 trained with each person weighed by one over their class's share, so
that its probabilities carry no class prior; it and its pools are chosen against the served route by
balanced top-1 (each class weighing the same), by leave one source out ({notes["folds_s"]:g} s of
folds, {notes["fold_workers"]} at a time). The dev set is not used.

{table(rows)}

{choice}

"""


def confidence_section(report: Mapping[str, Any]) -> str:
    rows, dev, deciles, notes = (report.get(k) for k in ("confidence", "confidence_dev", "confidence_dev_diagram", "confidence_notes"))
    if not rows or not dev or not deciles or not notes:
        return ""
    net = notes["dev_net_only"]
    return f"""## Confidence: how sure an answer is, calibrated ({notes["persons"]} training people, {notes["sources"]} sources; the dev set's {notes["dev_persons"]} once)

{made_by(report, "confidence")}Issue 38's variants as `docs/variants.md` declares them: an answer's `confidence` is the
probability that its class is right. K0 is the largest probability as the route gives it; K1 one
temperature; K2 a logistic model on six numbers the route computes (`core.calibration.SCORE_NAMES`).
Each is fitted on the training set's served and net-only answers with one source left out and scored
on that source's served answers: log loss of "the class is right" (the rule: lowest, within 0.005 the
simpler), the expected calibration error over ten equal-count bins (ECE), and top-1 of the surest
30, 50 and 70 %.

{table(rows)}

By the rule the confidence served is **{notes["chosen"]}** (`server.confidence_path`, written by
`facing fit-confidence`). Fitted on all the training set, it measures the dev set once, beside K0:

{table(dev)}

The dev set's reliability diagram under {notes["chosen"]} (deciles of confidence):

{table(deciles)}

On the dev set's people answered by the net alone (as when a frame's budget reads no landmarks for
them), {notes["chosen"]} gives a mean confidence of {net["mean confidence"]:.2f} where {100 * net["top-1"]:.1f} % are right (ECE {net["ECE"]:.3f}).

{confidence_breakdown_part(report.get("confidence_dev_breakdown"), notes["chosen"])}"""


def confidence_breakdown_part(rows: Sequence[Mapping[str, Any]] | None, chosen: str) -> str:
    if not rows:
        return ""
    return f"""The dev set under {chosen} by the label's class, the person's height and source: where the
confidence runs above the share right (a positive gap) or below it.

{table(rows)}

"""


def view_section(report: Mapping[str, Any]) -> str:
    rows, measured, estimates, notes = (report.get(k) for k in ("view", "view_measured", "view_estimates", "view_notes"))
    if not rows or not measured or not estimates or not notes:
        return ""
    pitch = f", {notes['pets_camera_pitch_deg']:g}° down" if "pets_camera_pitch_deg" in notes else ""
    return f"""## The view found from the frame's people, with no camera model

{made_by(report, "view")}Issue 38's variants as `docs/variants.md` declares them: V0 takes every frame to be seen at eye
level; V2 fits the people's box heights against their foot points' rows (`core.view`) and reads the
frame as seen from above where the camera comes out 2.5 m up or higher. The training sets (PETS
train persons on their labelled boxes, every 8th frame; the eye-level training set), no camera
model given:

{table(rows)}

By the rule (V2 if it raises PETS train's top-1 and costs the eye-level training set at most half a
point) the view served is **{notes["chosen"]}** (`--landmarks.view-from-people`). Measured once,
after the choice:

{table(measured)}

The estimates against PETS's calibration ({notes["pets_camera_height_m"]:g} m up{pitch}), the pitch from each
estimate's horizon with PETS's focal length and centre:

{table(estimates)}

{view_streams_part(report)}"""


def view_scenes_section(report: Mapping[str, Any]) -> str:
    rows, notes = report.get("view_scenes"), report.get("view_scenes_notes")
    if not rows or not notes:
        return ""
    return f"""## The view estimate against known cameras

{made_by(report, "view_scenes")}PETS has one camera; these are {notes["scenes_per_height"]} synthetic scenes per camera height,
each of {notes["people"]} posed anny bodies (the body model, phenotypes and poses of `facing synth`) at
random places and yaws on the floor, seen by a camera pitched to look 5 to 25 m ahead with a field of
view of 45–65° and a slight roll. Each body's box is its projected mesh's: the estimate
(`core.view`, V2's constants, nothing fitted here) reads boxes, so a detector's errors are not in
these numbers. "Elevated called right": the frame read as seen from above exactly where the camera
is 2.5 m up or higher (a scene the estimate cannot read stays at eye level); the pitch is the one
its horizon gives.

{table(rows)}

"""


def view_streams_part(report: Mapping[str, Any]) -> str:
    rows, measured, notes = (report.get(k) for k in ("view_streams", "view_streams_measured", "view_stream_notes"))
    if not rows or not notes:
        return ""
    after = (
        f"Measured once, after the choice:\n\n{table(measured)}\n"
        if measured
        else "With V2 chosen, a stream reads each frame alone, as measured above.\n"
    )
    found = report.get("view_streams_found")
    if found:
        after += f"""
Not in the rule, which was declared on labelled boxes: the same training stream as the detector
finds it (top-1 of all the labelled people, no camera model), what a stream has:

{table(found)}
"""
    return f"""### Over a stream's frames (V3)

V3 fits the same line to the people of a stream's last {notes["window_frames"]} frames, the frame's
own included. PETS train persons streamed on their labelled boxes, all {notes["train_frames"]}
labelled frames in order, no camera model:

{table(rows)}

By the rule (V3 if it raises the top-1 over V2 with heights no worse) streams read **{notes["chosen"]}**
(`--landmarks.view-frames`). {after}
"""


Section = Callable[[Mapping[str, Any]], str]
# The page's order. The registry names these functions, so it cannot be read from there without a
# circle of imports; tests/bench/test_registry.py holds the registry to this order.
SECTIONS: tuple[Section, ...] = (
    classifier_section,
    orientation_section,
    variants_section,
    eyelevel_section,
    eyelevel_train_section,
    heads_section,
    heads_prior_section,
    confidence_section,
    view_section,
    view_scenes_section,
    robot_section,
    detection_section,
    rest_section,
    stream_section,
    pace_section,
    rereading_section,
    lighter_section,
    ros2_section,
    bag_section,
    providers_section,
    threads_section,
    precision_section,
    tracking_section,
    memory_section,
    soak_section,
)


def benchmarks_markdown(report: Mapping[str, Any]) -> str:
    """The whole of ``docs/benchmarks.md``: the head, then each section the report has records for."""
    return page_head(report) + "".join(section(report) for section in SECTIONS)


# --- docs/home.md -----------------------------------------------------------------------------


def real_people_note(recorded: Sequence[Mapping[str, Any]]) -> str:
    """What the home report's people are, and the eye-level dev set's real-people numbers
    (``recorded``: the eye-level rows of ``docs/benchmarks.json``) beside them."""
    rows = {r["route"]: r for r in recorded}
    net, served = rows.get(eyelevel.NET_ROUTE), rows.get(eyelevel.SERVED_ROUTE)
    real = (
        f"On real people near eye level (the eye-level dev set, `docs/benchmarks.md`) the net alone reads "
        f"{net['top-1 (all)']:.1%} top-1 and the served net + 3D landmarks {served['top-1 (all)']:.1%}."
        if net and served
        else "The eye-level dev set's real-people numbers are in `docs/benchmarks.md`."
    )
    return (
        "**Read these numbers as the renderer's.** The people here are rendered by the same `facing synth` "
        "renderer that the orientation net is trained on, so they flatter the net: they prove the planner, the "
        f"looks and the driving, not the net's eye on real people. {real}"
    )


def home_target_note(summary: Mapping[str, Any], comparison: Sequence[Mapping[str, Any]], seeds: Sequence[int]) -> str:
    """The repositioning issue's targets against this run's numbers."""
    unreachable = summary["goals planned"] - summary["goals reachable"]
    plan_ms = summary["plan on a 400×400 grid, first on a new map, median (ms)"]
    return (
        f"Against the targets of the repositioning issue: the face is seen after the move in"
        f" {summary['face visible after, among those'] * 100:.1f} % of the trials with a reachable frontal candidate (target ≥ 95 %;"
        f" {comparison[0]['face visible after, among those'] * 100:.1f} % pooled over the {len(seeds)} seeds below), {unreachable} goals"
        f" are unreachable and {summary['goals inside obstacles']} inside obstacles (target 0), and a plan on a 400 × 400 grid"
        f" takes {plan_ms} ms on a new map (target ≤ 5 ms)."
    )


def comparison_note(comparison: Sequence[Mapping[str, Any]]) -> str:
    """What the comparison table shows, read from its rows: who finds the people, who plans within one class."""
    # home.FOUND's column: home writes its page through this module, so this module cannot import it.
    found_key = "persons found (a detection at IoU ≥ 0.5 with the true box)"
    by_found = sorted(comparison, key=lambda r: -r[found_key])
    planned = "planned within one class, of those found (after the second look, where taken)"
    by_planned = sorted(comparison, key=lambda r: -r[planned])
    found = and_list([f"`{r['robot']}` {r[found_key]}" for r in by_found])
    within = and_list([f"`{r['robot']}` {r[planned]:.3f}" for r in by_planned])
    return f"Persons found, most first: {found}. Planned within one class of those found, best first: {within}."


def failure_note(outcomes: Sequence[Mapping[str, Any]], summary: Mapping[str, Any]) -> str:
    """What is left in the report's run: the failures with a reachable frontal candidate, and the planner's own record."""
    frontal = summary["trials where a reachable frontal candidate exists"]
    failed = [o for o in outcomes if o["frontal_exists"] and not o["face_after"]]
    seen_but_failed = [o for o in failed if "class_error" in o]
    from_behind = [o for o in seen_but_failed if math.cos(math.radians(o["theta_before"])) < -0.5]
    backs = [o for o in outcomes if "class_error" in o and math.cos(math.radians(o["theta_before"])) < -0.5]
    swapped = sum(o["class_error"] == 4 for o in backs)
    causes = and_list([f"{n} {cause}" for cause, n in Counter(o["result"] for o in failed).most_common()])
    planned, sound = summary["goals planned"], summary["goals reachable"] == summary["paths collision-free"] == summary["goals planned"]
    planner = (
        f"every one of the {planned} goals the planner gave was reachable along a collision-free path"
        if sound
        else f"of the {planned} goals the planner gave, {summary['goals reachable']} were reachable and"
        f" {summary['paths collision-free']} had a collision-free path"
    )
    return (
        f"What is left, in the report's run: {len(failed)} of the {frontal} trials with a reachable frontal candidate end without"
        f" the face{': ' + causes if causes else ''}. Of the {len(seen_but_failed)} where the person was found, {len(from_behind)}"
        f" had their back or a back quarter to the camera (θ between 120° and 240°); of all {len(backs)} people found so,"
        f" {swapped} were read front for back (four classes off). The planner's own part: {planner}, and"
        f" {summary['goals inside obstacles']} goals were inside an obstacle."
    )


def home_markdown(run: Mapping[str, Any], recorded_eyelevel: Sequence[Mapping[str, Any]]) -> str:
    """``docs/home.md`` of one run of ``python -m facing.bench.home``: ``run`` holds its ``command``,
    ``seconds``, ``seed`` and ``seeds``, ``summary``, ``comparison`` and ``outcomes``, the trials it
    pictured (``examples``) and the settings the text states (``setup``); ``recorded_eyelevel`` is
    the eye-level rows of ``docs/benchmarks.json``."""
    summary, comparison, outcomes, setup = run["summary"], run["comparison"], run["outcomes"], run["setup"]
    command, seconds, seeds, seed = run["command"], run["seconds"], run["seeds"], run["seed"]
    pictures = "\n\n".join(
        f"Trial {i}: {o['result']}; θ before {o['theta_before']}°, estimated {o.get('theta_estimate')}°, after {o.get('theta_after')}°.\n\n"
        f"![before](home/trial{i:03d}-before.jpg) ![after](home/trial{i:03d}-after.jpg) ![plan](home/trial{i:03d}-plan.png)"
        for i, o in [(i, outcomes[i]) for i in run["examples"]]
    )
    return f"""# The simulated home: repositioning to see the face

{real_people_note(recorded_eyelevel)}

Made by `{command}` in {seconds:.0f} s. The person is a synthetic body (the `facing synth`
renderer) in a 10 × 8 m home map with three rooms and furniture; the robot's 640×480 camera
(60° vertical field of view, 1 m high) sees them from 2.5–5 m. Detection (the bundled MoveNet
MultiPose at its default 256 px input, with the two tallest people's keypoints found again on
crops of their own; a detection is the person where it overlaps the body's true box at IoU ≥ 0.5,
and the robot acts on the most confident of those), classification (the bundled ONNX net, with
the refined keypoints' θ weighed in at κ = {setup["keypoint_kappa"]:g}, chosen on tuning seeds, `keypoint_orientation.py`;
`{setup["robot_env"]}`), floor position (the box's foot point and the camera model), planning
(`planning.planner` on the home map, robot radius {setup["robot_radius_m"]} m) and driving (a shortest
path on the inflated grid) are the product's own code. The robot looks twice: it drives first to
the plan's `second_look` (`planning.second_look`: the same range from the person, 20–90° round
them, reachable and in sight), looks again, and plans from there on both sightings fused, as
`POST /v1/plan` does with `"sightings"` (why twice, not once or three times: this module's docstring).
Success: the true θ seen from the goal is within ±45° of face on.

{home_target_note(summary, comparison, seeds)}

{table(pairs({k: v for k, v in summary.items() if k != "outcomes"}, "measure", "value"))}

"Face visible after" counts a robot that found no one, or got no goal, as seeing what it saw
before: it stays where it is. Outcomes (a trial that ends with the face seen after a move counts
as "face seen" whatever went before; "wrong class" is a class off by two or more in the facing
the robot planned with; "position or angle error" is a facing within one class whose goal still
did not see the face within ±45°):

{table(pairs(summary["outcomes"], "outcome", "trials"))}

## {len(comparison)} robots on the same trials

The same people, places, poses and views ({len(seeds)} × {summary["trials"]} trials, seeds {", ".join(map(str, seeds))}, pooled), seen by
each robot below (the report above is seed {seed} of the first); HOG runs at close range
(`{setup["hog_env"]}`).

{table(comparison)}

{comparison_note(comparison)}

{failure_note(outcomes, summary)}

## Examples (before, after, and the plan on the map: candidates grey to red, goal a star)

{pictures}
"""
