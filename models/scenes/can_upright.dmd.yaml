# The can standing upright on the table in front of the WAM, within reach of a side grasp
# (diagrams/can.yaml).  World: z up, the floor at z = 0.  The WAM base is mounted on the table
# top (z = 0.75) at the world origin; the robot faces +x.  The can's centre is 0.06 m above
# the table top (half its 0.12 m height), at the book's place of book_upright.dmd.yaml.
directives:
- add_model:
    name: table
    file: package://drake_hds/scene/table.sdf
- add_weld:
    parent: world
    child: table::table_top
    X_PC:
      translation: [0.45, 0.0, 0.75]
- add_model:
    name: arm
    file: package://drake_hds/wam/wam7.sdf
- add_weld:
    parent: world
    child: arm::wam_base
    X_PC:
      translation: [0.0, 0.0, 0.75]
- add_model:
    name: hand
    file: package://drake_hds/barrett_hand/bh280.sdf
# Public models mount the hand on the tool plate with a 180 deg yaw.
- add_weld:
    parent: arm::wam_link7
    child: hand::bh_ft_sensor
    X_PC:
      rotation: !Rpy { deg: [0.0, 0.0, 180.0] }
- add_model:
    name: can
    file: package://drake_hds/scene/can.sdf
    default_free_body_pose:
      can:
        base_frame: world
        translation: [0.8, -0.4, 0.81]
# The floor, its top at world z = 0: a can that leaves the table lands on it.
- add_model:
    name: floor
    file: package://drake_hds/scene/floor.sdf
- add_weld:
    parent: world
    child: floor::floor
