# The validation suite's stair episodes only (24 at 1 ms x 20): a quick check of stairs runs.
base: validation
terrains: [upstairs, downstairs]
