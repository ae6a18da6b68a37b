<?xml version="1.0" encoding="UTF-8"?>
<!-- A small user network: a two-lane road with a side road joining upstream, an on-ramp of two edges. -->
<nodes>
    <node id="A" x="0" y="0"/>
    <node id="S" x="700" y="150"/>
    <node id="B" x="1000" y="0"/>
    <node id="C" x="1800" y="0"/>
    <node id="R0" x="600" y="-150"/>
    <node id="R1" x="1500" y="-40"/>
    <node id="M" x="2200" y="0"/>
    <node id="E" x="2800" y="0"/>
    <node id="F" x="4000" y="0"/>
</nodes>
