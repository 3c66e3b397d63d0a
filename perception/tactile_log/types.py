"""The interaction types of the tactile log, their codes and their export colours."""

NONE, GRASPED, ON, IN, UNDER = 0, 1, 2, 3, 4
TYPE_NAMES = ("none", "grasped", "on", "in", "under")  # index = code
OBJECT_TYPES = (ON, IN, UNDER)  # contacts with another object (the single-task assumption picks one)
TYPE_COLOURS = {  # RGB of the coloured PLY and the PNG strip
    NONE: (255, 255, 255),   # white
    GRASPED: (0, 255, 0),    # green
    ON: (0, 0, 255),         # blue
    IN: (255, 255, 0),       # yellow
    UNDER: (255, 0, 0),      # red
}

