<?xml version="1.0"?>
<package format="2">
  <name>hn_drake_models</name>
  <version>0.1.0</version>
  <description>Head-neck multibody model of hn_drake (T1, lumped neck C7-C1, head).</description>
  <maintainer email="hn_drake@example.org">hn_drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
