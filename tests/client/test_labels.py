"""The one label layout (``facing.client.labels``): neighbours' labels never print over each other."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from facing.client.labels import place_labels

LINE = 16.0
boxes = st.lists(
    st.tuples(st.floats(0, 600), st.floats(0, 400), st.floats(10, 80), st.floats(20, 300)),
    min_size=1,
    max_size=8,
)


@settings(max_examples=1000, deadline=None)
@given(boxes)
def test_labels_never_overlap_where_the_image_has_room_for_them(people: list[tuple[float, float, float, float]]) -> None:
    placed = place_labels(people, [7.5 * len(f"#{i} 123° c4") for i in range(len(people))], 480, LINE)
    for i, a in enumerate(placed):
        for b in placed[i + 1 :]:
            assert not a.overlaps(b), (a, b)
    tallest = max(range(len(people)), key=lambda i: people[i][3])
    assert placed[tallest].y == max(LINE, people[tallest][1] - 4)  # the nearest keeps the place above its box


def test_two_neighbours_labels_are_put_on_two_rows() -> None:
    placed = place_labels([(100, 100, 40, 120), (110, 102, 40, 118)], [70.0, 70.0], 480, LINE)
    assert placed[0].y != placed[1].y and not placed[0].overlaps(placed[1])
    assert placed[0].y == 96.0  # the taller keeps the row above its box


def test_a_label_with_nowhere_free_overlaps_rather_than_vanishes() -> None:
    placed = place_labels([(0, 0, 40, 30), (0, 0, 40, 20)], [70.0, 70.0], 16, LINE)
    assert [p.y for p in placed] == [16.0, 16.0]
