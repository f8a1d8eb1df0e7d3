# A path from a waypoint file: path=custom path.file=FILE scene=NAME (format in the README).
name: custom
scene: null           # set scene=blocks|mountains on the command line (or `scene:` in a YAML file)
file: ???             # CSV (x,y per line) or YAML (list of [x, y], or a mapping with `waypoints`)
altitude: null        # null = the file's `altitude`, else 2.5 m
start_heading: null   # null = the file's `start_heading`, else the bearing of the first segment
