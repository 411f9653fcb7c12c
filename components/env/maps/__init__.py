"""Maps: the GridMap type, file formats, built-in rooms and a random room generator."""
