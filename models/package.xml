<?xml version="1.0"?>
<package format="2">
  <name>structdyn</name>
  <version>0.1.0</version>
  <description>Robot and scene models of structdyn: Baxter, Sawyer, a Robotiq 2F-85-like gripper, table and objects.</description>
  <maintainer email="structdyn@example.invalid">structdyn</maintainer>
  <license>BSD-3-Clause</license>
</package>
