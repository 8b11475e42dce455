<?xml version="1.0"?>
<package format="2">
  <name>pih_drake</name>
  <version>0.1.0</version>
  <description>Models of the pih_drake peg-in-hole cell: UR5, Robotiq 2F-85, pipe, brass fitting.</description>
  <maintainer email="dev@pih-drake.invalid">pih_drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
