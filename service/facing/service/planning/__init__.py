"""Planning: where the robot should stand to see a person's face. Owns the repositioning planner
(``planner``), occupancy grids and map files (``grid``), the second look (``second_look``) and the
plan's picture (``plan_image``). Pure functions over poses and grids; may import ``facing.core`` only."""
