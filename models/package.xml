<?xml version="1.0"?>
<!-- Lets Drake's PackageMap resolve the project's models as package://drake_hds/... -->
<package format="2">
  <name>drake_hds</name>
  <version>0.1.0</version>
  <description>Barrett WAM 7-DoF arm, BarrettHand BH8-280 with a wrist force/torque sensor, table, book and obstacle models, and the scenes built from them.</description>
  <maintainer email="drake-hds@example.org">drake_hds</maintainer>
  <license>BSD-3-Clause</license>
</package>
