# Drake model directives of the pih_drake cell (../shared/DESIGN.md).
# pih_drake.cell.build_cell() processes these after overriding the two scenario poses
# (world -> ur5::base_link from poses.X_WB, world -> feeder::feeder from poses.X_WH, the
# table from poses.table_top_z_m); the values written here are those of
# models/default_scenario.yaml (tests/test_cell.py checks they agree). It then adds what
# directives cannot express: the fitting's spring-loaded slide joint, the pipe's two locked
# grasp-offset joints and the tcp frame (poses.X_FT).
directives:
- add_model:
    name: table
    file: package://pih_drake/table.sdf
- add_weld:
    parent: world
    child: table::table
    X_PC:
      translation: [0.25, 0.0, 0.0]
- add_model:
    name: ur5
    file: package://pih_drake/ur5.urdf
- add_weld:
    parent: world
    child: ur5::base_link
    X_PC:
      translation: [0.0, 0.0, 0.0]
      rotation: !Rpy {deg: [0.0, 0.0, 0.0]}
- add_model:
    name: gripper
    file: package://pih_drake/robotiq_2f85.sdf
- add_weld:
    parent: ur5::tool0
    child: gripper::robotiq_2f85_base
- add_model:
    name: feeder
    file: package://pih_drake/feeder.sdf
- add_weld:
    parent: world
    child: feeder::feeder
    X_PC:
      translation: [0.65, 0.0, 0.20]
      rotation: !Rpy {deg: [0.0, -90.0, 0.0]}
- add_model:
    name: fitting
    file: package://pih_drake/brass_fitting.sdf
- add_model:
    name: pipe
    file: package://pih_drake/pipe.sdf
