<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="in_main" from="A" to="B" numLanes="2" speed="29.06" priority="3"/>
    <edge id="side" from="S" to="B" numLanes="1" speed="29.06" priority="1"/>
    <edge id="main2" from="B" to="C" numLanes="2" speed="29.06" priority="3"/>
    <edge id="main3" from="C" to="M" numLanes="2" speed="29.06" priority="3"/>
    <edge id="ramp1" from="R0" to="R1" numLanes="1" speed="29.06" priority="1"/>
    <edge id="ramp2" from="R1" to="M" numLanes="1" speed="29.06" priority="1"/>
    <edge id="merge" from="M" to="E" numLanes="3" speed="29.06" priority="3"/>
    <edge id="after" from="E" to="F" numLanes="2" speed="29.06" priority="3"/>
</edges>
