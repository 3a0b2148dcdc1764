from __future__ import annotations

import numpy as np
import pytest

from facing.core.geometry import CameraModel, project_ground
from facing.service.tracking.tracking import Tracker, walking_theta_deg

BOX = [100.0, 50.0, 30.0, 80.0]


def walk(tracker: Tracker, start: list[float], per_second: list[float], seconds: float, fps: float = 7.0, angle: float = 0.0):
    answers = []
    for step in range(int(seconds * fps) + 1):
        t = step / fps
        box = np.array([[v + d * t for v, d in zip(start, per_second)]])
        answers.append(tracker.update(box, np.array([angle]), t)[0])
    return answers


def test_a_person_keeps_their_id_while_walking() -> None:
    answers = walk(Tracker(), BOX, [35.0, 0.0, 0.0, 0.0], 2.0)
    assert len({a.track_id for a in answers}) == 1


def test_a_walker_keeps_their_id_across_dropped_frames_because_the_filter_predicts_where_they_go() -> None:
    tracker = Tracker()
    first = walk(tracker, BOX, [70.0, 0.0, 0.0, 0.0], 1.0)[-1]  # at x = 170 after 1 s
    # Four frames dropped: the person moved 40 px, more than their width, so the last box and
    # the new one do not overlap at all; the predicted box does.
    later = tracker.update(np.array([[170.0 + 70.0 * 4 / 7, 50.0, 30.0, 80.0]]), np.array([0.0]), 1.0 + 4 / 7)[0]
    assert later.track_id == first.track_id


def test_two_people_get_two_ids_in_the_order_of_their_boxes() -> None:
    tracker = Tracker()
    first = tracker.update(np.array([[0.0, 0.0, 30.0, 80.0], [200.0, 0.0, 30.0, 80.0]]), np.array([0.0, 180.0]), 0.0)
    swapped = tracker.update(np.array([[201.0, 0.0, 30.0, 80.0], [1.0, 0.0, 30.0, 80.0]]), np.array([180.0, 0.0]), 0.1)
    assert [a.track_id for a in swapped] == [first[1].track_id, first[0].track_id]


def test_orientation_is_smoothed_on_the_circle() -> None:
    tracker = Tracker(smoothing=0.5)
    tracker.update(np.array([BOX]), np.array([350.0]), 0.0)
    answer = tracker.update(np.array([BOX]), np.array([10.0]), 0.1)
    assert min(answer[0].smoothed_deg, 360 - answer[0].smoothed_deg) < 1e-6  # 0°, not 180°


def test_stillness_counts_from_the_last_movement() -> None:
    tracker = Tracker()
    walk(tracker, BOX, [40.0, 0.0, 0.0, 0.0], 1.0)  # ends at x = 140 at t = 1 s
    still = None
    for step in range(1, 36):
        still = tracker.update(np.array([[140.0, 50.0, 30.0, 80.0]]), np.array([0.0]), 1.0 + step / 7)[0]
    assert still is not None and 4.0 < still.still_s <= 5.0  # 5 s standing; the last second's motion lags a little
    assert still.walking_deg is None and still.fused_deg == still.smoothed_deg


def test_lost_tracks_are_forgotten() -> None:
    tracker = Tracker(max_misses=2)
    tracker.update(np.array([BOX]), np.array([0.0]), 0.0)
    for t in range(3):
        tracker.update(np.zeros((0, 4)), np.zeros(0), 0.1 * (t + 1))
    assert tracker.tracks == []


def test_tracks_predict_their_boxes_at_constant_velocity() -> None:
    tracker = Tracker()
    walk(tracker, BOX, [10.0, 0.0, 0.0, 0.0], 2.0)  # at x = 120 at t = 2
    predicted = tracker.predicted_boxes(3.0, 640, 480)
    assert predicted.shape == (1, 4) and 127.0 < predicted[0, 0] < 133.0


def test_a_track_walking_out_of_the_frame_is_clipped_then_no_longer_carried() -> None:
    # The regression: a predicted box drifted wholly past the right edge and reached the crop.
    tracker = Tracker()
    walk(tracker, [500.0, 200.0, 40.0, 100.0], [60.0, 0.0, 0.0, 0.0], 1.0)  # at x = 560 at t = 1, 40 px wide
    assert tracker.predicted_boxes(1.5, 640, 480)[0, 2] == pytest.approx(40.0, abs=2)  # x ≈ 590: wholly inside
    clipped = tracker.predicted_boxes(1.9, 640, 480)  # x ≈ 614: about 26 of its 40 px inside
    assert clipped.shape == (1, 4) and clipped[0, 0] + clipped[0, 2] == 640 and 20 < clipped[0, 2] < 32
    assert tracker.predicted_boxes(2.3, 640, 480).shape == (0, 4)  # x ≈ 638: gone
    assert tracker.predicted_boxes(30.0, 640, 480).shape == (0, 4)  # far past the edge


@pytest.mark.parametrize(("velocity", "theta"), [((0.0, 1.0), 0.0), ((1.0, 0.0), 90.0), ((0.0, -1.0), 180.0), ((-1.0, 0.0), 270.0)])
def test_walking_in_the_image_reads_like_orientation_md(velocity: tuple[float, float], theta: float) -> None:
    # Down the image is toward the camera (θ 0°), image-right is θ 90°.
    assert walking_theta_deg(velocity, None) == pytest.approx(theta)


def test_walking_on_the_floor_is_relative_to_the_bearing_to_the_camera() -> None:
    # 5 m ahead, walking to the robot's left (+y): the camera sees them face image-left, θ 270°.
    assert walking_theta_deg((0.0, 1.0), (5.0, 0.0)) == pytest.approx(270.0)
    # Walking straight at the camera is θ 0° wherever they are.
    assert walking_theta_deg((-3.0, -4.0), (3.0, 4.0)) == pytest.approx(0.0, abs=1e-9)


def test_a_walker_rightward_is_fused_toward_90_degrees_and_fusion_can_be_turned_off() -> None:
    fused = walk(Tracker(), BOX, [60.0, 0.0, 0.0, 0.0], 2.0, angle=180.0)[-1]  # the net says back view
    assert fused.walking_deg == pytest.approx(90.0, abs=3.0)
    assert 90.0 < fused.fused_deg < 160.0 and fused.smoothed_deg == pytest.approx(180.0)
    plain = walk(Tracker(walking_weight=0.0), BOX, [60.0, 0.0, 0.0, 0.0], 2.0, angle=180.0)[-1]
    assert plain.fused_deg == pytest.approx(180.0)


def test_with_a_camera_model_walking_speed_is_in_metres_per_second() -> None:
    camera = CameraModel(fx=500, fy=500, cx=320, cy=240, height_m=1.2, pitch_rad=0.2)
    tracker = Tracker()
    answer = None
    for step in range(15):
        t = step / 7
        x, y = 6.0, -0.5 + 0.8 * t  # 0.8 m/s to the robot's left, 6 m ahead
        u, v = project_ground(camera, x, y)
        answer = tracker.update(np.array([[u - 20, v - 100, 40.0, 100.0]]), np.array([270.0]), t, camera)[0]
    assert answer is not None and answer.speed_unit == "m/s" and answer.track_id == 1
    assert answer.speed == pytest.approx(0.8, rel=0.1)
    assert answer.walking_deg is not None and 250.0 < answer.walking_deg < 290.0


@pytest.mark.parametrize("jump_s", [1e308, -1e308, 11.0, -5.0, 1e15])
def test_a_clock_that_jumps_starts_the_tracks_afresh_and_tracking_goes_on(jump_s: float) -> None:
    # The regression: one frame stamped 1e308 s moved every filter to infinity, and every later frame failed.
    tracker = Tracker()
    first = walk(tracker, BOX, [35.0, 0.0, 0.0, 0.0], 1.0)[-1]
    jumped = tracker.update(np.array([BOX]), np.array([0.0]), 1.0 + jump_s)[0]
    assert jumped.track_id != first.track_id and len(tracker.tracks) == 1
    after = tracker.update(np.array([BOX]), np.array([0.0]), 1.0 + jump_s + 0.2)[0]
    assert after.track_id == jumped.track_id
    assert np.all(np.isfinite(tracker.predicted_boxes(1.0 + jump_s + 0.3, 640, 480)))
    assert np.isfinite([after.smoothed_deg, after.fused_deg, after.speed, after.still_s]).all()


def test_capture_jitter_keeps_the_tracks() -> None:
    tracker = Tracker()
    first = walk(tracker, BOX, [35.0, 0.0, 0.0, 0.0], 1.0)[-1]
    last_box = [BOX[0] + 35.0, *BOX[1:]]
    assert tracker.update(np.array([last_box]), np.array([0.0]), 0.5)[0].track_id == first.track_id  # half a second back


def test_an_answer_of_weight_zero_leaves_the_tracks_theta_as_it_was() -> None:
    tracker = Tracker(smoothing=0.5)
    box = np.array([[100.0, 100.0, 40.0, 200.0]])
    tracker.update(box, np.array([10.0]), 0.0)
    carried = tracker.update(box, np.array([200.0]), 0.1, weights=np.array([0.0]))[0]
    assert carried.smoothed_deg == pytest.approx(10.0)
    moved = tracker.update(box, np.array([50.0]), 0.2, weights=np.array([1.0]))[0]
    assert moved.smoothed_deg == pytest.approx(30.0, abs=1.0)  # half way, as smoothing 0.5 asks


def test_a_net_only_answer_for_a_tall_person_does_not_move_a_track_while_landmarks_are_on() -> None:
    from facing.service.perception.landmark_orientation import NET_MAX_HEIGHT_PX, track_weight

    tall, small = NET_MAX_HEIGHT_PX + 50, NET_MAX_HEIGHT_PX - 20
    assert track_weight(("net",), tall, landmarks_on=True, elevated=True) == 0.0
    assert track_weight(("net",), tall, landmarks_on=False) == 1.0  # without landmarks the net is all there is
    assert track_weight(("net",), small, landmarks_on=True, elevated=True) == 1.0
    assert track_weight(("net",), small, landmarks_on=True, elevated=False) == 0.0  # at eye level it is near chance
    assert track_weight(("landmarks",), tall, landmarks_on=True) == 1.0
    assert track_weight(("net", "keypoints"), tall, landmarks_on=True) == 1.0


def three_people() -> np.ndarray:
    return np.array([[100.0, 100.0, 40.0, 100.0], [300.0, 100.0, 40.0, 120.0], [500.0, 100.0, 40.0, 110.0]])


def test_new_people_are_due_first_then_the_reading_longest_ago() -> None:
    tracker = Tracker()
    boxes = three_people()
    assert tracker.due_order(boxes, 0.0) == [1, 2, 0]  # nobody read: the tallest first
    nan = np.nan
    tracker.update(boxes, np.zeros(3), 0.0, read_confidences=np.array([0.6, nan, nan]))  # 0 read at t = 0
    tracker.update(boxes, np.zeros(3), 0.5, read_confidences=np.array([nan, 0.6, nan]))  # 1 read at t = 0.5
    assert tracker.due_order(boxes, 1.0) == [2, 0, 1]  # 2 never read; 0 read a second ago; 1 half a second ago
    tracker.update(boxes, np.zeros(3), 1.0, read_confidences=np.array([nan, nan, 0.6]))
    answered = tracker.update(boxes, np.zeros(3), 1.5)
    assert [a.landmarks_age_s for a in answered] == [1.5, 1.0, 0.5]
    newcomer = np.concatenate([boxes, [[650.0, 300.0, 20.0, 50.0]]])
    assert tracker.due_order(newcomer, 2.0)[0] == 3  # a new track before any read one, however small


def test_an_unsure_reading_and_a_turning_person_are_due_sooner() -> None:
    boxes = three_people()[:2]
    unsure = Tracker()
    unsure.update(boxes, np.zeros(2), 0.0, read_confidences=np.array([0.9, 0.2]))
    assert unsure.due_order(boxes, 0.5) == [1, 0]  # read at the same time; the second less sure
    turning = Tracker()
    turning.update(boxes, np.zeros(2), 0.0, read_confidences=np.array([0.5, 0.5]))
    for step in range(1, 5):  # the first turns 30° every tenth of a second; the second stays
        turning.update(boxes, np.array([30.0 * step, 0.0]), 0.1 * step)
    assert turning.due_order(boxes, 0.5) == [0, 1]
    assert turning.due_order(boxes, 0.5) == turning.due_order(boxes, 0.5)  # asking changes nothing
