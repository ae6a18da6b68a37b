<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T12:45:55.665302+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="custom.nod.xml"/>
        <edge-files value="custom.edg.xml"/>
    </input>

    <output>
        <output-file value="custom.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,-150.00,4000.00,150.00" origBoundary="0.00,-150.00,4000.00,150.00" projParameter="!"/>

    <edge id=":B_0" function="internal">
        <lane id=":B_0_0" index="0" speed="29.06" length="15.16" shape="988.84,-4.80 1004.00,-4.80"/>
        <lane id=":B_0_1" index="1" speed="29.06" length="15.16" shape="988.84,-1.60 1004.00,-1.60"/>
    </edge>
    <edge id=":B_2" function="internal">
        <lane id=":B_2_0" index="0" speed="20.36" length="15.06" shape="989.98,3.22 993.02,1.52 995.89,-0.03 999.31,-1.16 1004.00,-1.60"/>
    </edge>
    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" speed="29.06" length="0.10" shape="1800.00,-4.80 1800.00,-4.80"/>
        <lane id=":C_0_1" index="1" speed="29.06" length="0.10" shape="1800.00,-1.60 1800.00,-1.60"/>
    </edge>
    <edge id=":E_0" function="internal">
        <lane id=":E_0_0" index="0" speed="29.06" length="8.00" shape="2796.00,-4.80 2804.00,-4.80"/>
        <lane id=":E_0_1" index="1" speed="29.06" length="8.00" shape="2796.00,-1.60 2804.00,-1.60"/>
    </edge>
    <edge id=":M_0" function="internal">
        <lane id=":M_0_0" index="0" speed="29.06" length="6.99" shape="2198.46,-1.69 2201.46,-8.00"/>
    </edge>
    <edge id=":M_1" function="internal">
        <lane id=":M_1_0" index="0" speed="29.06" length="3.00" shape="2198.46,-4.80 2201.46,-4.80"/>
        <lane id=":M_1_1" index="1" speed="29.06" length="3.00" shape="2198.46,-1.60 2201.46,-1.60"/>
    </edge>
    <edge id=":R1_0" function="internal">
        <lane id=":R1_0_0" index="0" speed="29.06" length="0.10" shape="1500.09,-41.60 1500.19,-41.59"/>
    </edge>

    <edge id="after" from="E" to="F" priority="3">
        <lane id="after_0" index="0" speed="29.06" length="1196.00" shape="2804.00,-4.80 4000.00,-4.80"/>
        <lane id="after_1" index="1" speed="29.06" length="1196.00" shape="2804.00,-1.60 4000.00,-1.60"/>
    </edge>
    <edge id="in_main" from="A" to="B" priority="3">
        <lane id="in_main_0" index="0" speed="29.06" length="988.84" shape="0.00,-4.80 988.84,-4.80"/>
        <lane id="in_main_1" index="1" speed="29.06" length="988.84" shape="0.00,-1.60 988.84,-1.60"/>
    </edge>
    <edge id="main2" from="B" to="C" priority="3">
        <lane id="main2_0" index="0" speed="29.06" length="796.00" acceleration="1" shape="1004.00,-4.80 1800.00,-4.80"/>
        <lane id="main2_1" index="1" speed="29.06" length="796.00" shape="1004.00,-1.60 1800.00,-1.60"/>
    </edge>
    <edge id="main3" from="C" to="M" priority="3">
        <lane id="main3_0" index="0" speed="29.06" length="398.46" shape="1800.00,-4.80 2198.46,-4.80"/>
        <lane id="main3_1" index="1" speed="29.06" length="398.46" shape="1800.00,-1.60 2198.46,-1.60"/>
    </edge>
    <edge id="merge" from="M" to="E" priority="3">
        <lane id="merge_0" index="0" speed="29.06" length="594.54" acceleration="1" shape="2201.46,-8.00 2796.00,-8.00"/>
        <lane id="merge_1" index="1" speed="29.06" length="594.54" shape="2201.46,-4.80 2796.00,-4.80"/>
        <lane id="merge_2" index="2" speed="29.06" length="594.54" shape="2201.46,-1.60 2796.00,-1.60"/>
    </edge>
    <edge id="ramp1" from="R0" to="R1" priority="1">
        <lane id="ramp1_0" index="0" speed="29.06" length="906.59" shape="600.19,-151.59 1500.09,-41.60"/>
    </edge>
    <edge id="ramp2" from="R1" to="M" priority="1">
        <lane id="ramp2_0" index="0" speed="29.06" length="699.41" shape="1500.19,-41.59 2198.46,-1.69"/>
    </edge>
    <edge id="side" from="S" to="B" priority="1">
        <lane id="side_0" index="0" speed="29.06" length="325.01" shape="699.28,148.57 989.98,3.22"/>
    </edge>

    <junction id="A" type="dead_end" x="0.00" y="0.00" incLanes="" intLanes="" shape="0.00,0.00 0.00,-6.40"/>
    <junction id="B" type="priority" x="1000.00" y="0.00" incLanes="in_main_0 in_main_1 side_0" intLanes=":B_0_0 :B_0_1 :B_2_0" shape="1004.00,0.00 1004.00,-6.40 988.84,-6.40 988.84,0.00 989.27,1.79 990.70,4.65 993.38,3.21 995.38,2.04 997.07,1.14 998.82,0.51 1001.01,0.13">
        <request index="0" response="000" foes="100" cont="0"/>
        <request index="1" response="000" foes="100" cont="0"/>
        <request index="2" response="011" foes="011" cont="0"/>
    </junction>
    <junction id="C" type="priority" x="1800.00" y="0.00" incLanes="main2_0 main2_1" intLanes=":C_0_0 :C_0_1" shape="1800.00,0.00 1800.00,-6.40 1800.00,0.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="E" type="priority" x="2800.00" y="0.00" incLanes="merge_0 merge_1 merge_2" intLanes=":E_0_0 :E_0_1" shape="2804.00,0.00 2804.00,-6.40 2800.97,-7.23 2799.03,-8.77 2797.79,-9.36 2796.00,-9.60 2796.00,0.00">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="F" type="dead_end" x="4000.00" y="0.00" incLanes="after_0 after_1" intLanes="" shape="4000.00,-6.40 4000.00,0.00"/>
    <junction id="M" type="priority" x="2200.00" y="0.00" incLanes="ramp2_0 main3_0 main3_1" intLanes=":M_0_0 :M_1_0 :M_1_1" shape="2201.46,0.00 2201.46,-9.60 2198.46,-3.29 2198.46,0.00">
        <request index="0" response="000" foes="000" cont="0"/>
        <request index="1" response="000" foes="000" cont="0"/>
        <request index="2" response="000" foes="000" cont="0"/>
    </junction>
    <junction id="R0" type="dead_end" x="600.00" y="-150.00" incLanes="" intLanes="" shape="600.00,-150.00 600.39,-153.18"/>
    <junction id="R1" type="priority" x="1500.00" y="-40.00" incLanes="ramp1_0" intLanes=":R1_0_0" shape="1500.10,-39.99 1500.29,-43.19 1499.90,-40.01">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="S" type="dead_end" x="700.00" y="150.00" incLanes="" intLanes="" shape="700.00,150.00 698.57,147.14"/>

    <connection from="in_main" to="main2" fromLane="0" toLane="0" via=":B_0_0" dir="s" state="M"/>
    <connection from="in_main" to="main2" fromLane="1" toLane="1" via=":B_0_1" dir="s" state="M"/>
    <connection from="main2" to="main3" fromLane="0" toLane="0" via=":C_0_0" dir="s" state="M"/>
    <connection from="main2" to="main3" fromLane="1" toLane="1" via=":C_0_1" dir="s" state="M"/>
    <connection from="main3" to="merge" fromLane="0" toLane="1" via=":M_1_0" dir="s" state="M"/>
    <connection from="main3" to="merge" fromLane="1" toLane="2" via=":M_1_1" dir="s" state="M"/>
    <connection from="merge" to="after" fromLane="1" toLane="0" via=":E_0_0" dir="s" state="M"/>
    <connection from="merge" to="after" fromLane="2" toLane="1" via=":E_0_1" dir="s" state="M"/>
    <connection from="ramp1" to="ramp2" fromLane="0" toLane="0" via=":R1_0_0" dir="s" state="M"/>
    <connection from="ramp2" to="merge" fromLane="0" toLane="0" via=":M_0_0" dir="s" state="M"/>
    <connection from="side" to="main2" fromLane="0" toLane="1" via=":B_2_0" dir="s" state="m"/>

    <connection from=":B_0" to="main2" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":B_0" to="main2" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":B_2" to="main2" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":C_0" to="main3" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_0" to="main3" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":E_0" to="after" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":E_0" to="after" fromLane="1" toLane="1" dir="s" state="M"/>
    <connection from=":M_0" to="merge" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":M_1" to="merge" fromLane="0" toLane="1" dir="s" state="M"/>
    <connection from=":M_1" to="merge" fromLane="1" toLane="2" dir="s" state="M"/>
    <connection from=":R1_0" to="ramp2" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
