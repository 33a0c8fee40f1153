format_version: 1
robot: &a {body: *a}
