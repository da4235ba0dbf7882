<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="StewartPneumatic"
  guid="{6c1f3f8e-2b6e-4d59-9a51-5d2f0c7b7a01}"
  description="Electro-pneumatic 6-DOF Stewart platform: rigid platform on six pneumatic cylinders with compliant rods, friction and end stops"
  author="StewartPneumatic developers"
  version="0.1.0"
  license="BSD-2-Clause"
  generationTool="hand-maintained"
  variableNamingConvention="structured"
  numberOfEventIndicators="31">
  <ModelExchange
    modelIdentifier="StewartPneumatic"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="model_plant.c"/>
      <File name="fmi2_layer.c"/>
      <File name="fmu_layer.c"/>
      <File name="fmi_common.c"/>
      <File name="physics.c"/>
      <File name="linalg.c"/>
      <File name="integrator.c"/>
    </SourceFiles>
  </ModelExchange>
  <CoSimulation
    modelIdentifier="StewartPneumatic"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="model_plant.c"/>
      <File name="fmi2_layer.c"/>
      <File name="fmu_layer.c"/>
      <File name="fmi_common.c"/>
      <File name="physics.c"/>
      <File name="linalg.c"/>
      <File name="integrator.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="1"><BaseUnit/></Unit>
    <Unit name="J/(kg.K)"><BaseUnit m="2" s="-2" K="-1"/></Unit>
    <Unit name="K"><BaseUnit K="1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="N.m/rad"><BaseUnit kg="1" m="2" s="-2" rad="-1"/><DisplayUnit name="N.m/deg" factor="0.017453292519943295"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/><DisplayUnit name="N.m.s/deg" factor="0.017453292519943295"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="Pa"><BaseUnit kg="1" m="-1" s="-2"/><DisplayUnit name="bar" factor="1e-05"/></Unit>
    <Unit name="Pa/s"><BaseUnit kg="1" m="-1" s="-3"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="kg/s"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/></Unit>
    <Unit name="kg/(s.V)"><BaseUnit m="-2" s="2" A="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/><DisplayUnit name="mm" factor="1000"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="m2"><BaseUnit m="2"/></Unit>
    <Unit name="m3"><BaseUnit m="3"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m3/(s.Pa)"><BaseUnit kg="-1" m="4" s="1"/></Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="CSMethod">
      <Enumeration>
        <Item name="auto" value="1" description="explicit (ERK) while it is cheap, implicit (DIRK) while the explicit method is stiffness-bound"/>
        <Item name="explicit" value="2" description="SUNDIALS ARKODE ERKStep, Bogacki-Shampine 3(2) pair"/>
        <Item name="implicit" value="3" description="SUNDIALS ARKODE ARKStep, ESDIRK 3(2) with a Jacobian kept across steps"/>
        <Item name="bdf" value="4" description="SUNDIALS CVODE (BDF), the accuracy reference"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Events: initialisation, stick-slip transitions, end-stop contacts"/>
    <Category name="logStatusWarning" description="Calls that return fmi2Warning"/>
    <Category name="logStatusDiscard" description="Calls that return fmi2Discard"/>
    <Category name="logStatusError" description="Calls that return fmi2Error"/>
    <Category name="logStatusFatal" description="Calls that return fmi2Fatal"/>
    <Category name="logAll" description="All of the above"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="5.0" tolerance="1e-06"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="u[1]" valueReference="1" description="Valve command voltage of leg 1, saturated at u_max" causality="input" variability="continuous">
      <Real unit="V" nominal="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="u[2]" valueReference="2" description="Valve command voltage of leg 2, saturated at u_max" causality="input" variability="continuous">
      <Real unit="V" nominal="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="u[3]" valueReference="3" description="Valve command voltage of leg 3, saturated at u_max" causality="input" variability="continuous">
      <Real unit="V" nominal="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="u[4]" valueReference="4" description="Valve command voltage of leg 4, saturated at u_max" causality="input" variability="continuous">
      <Real unit="V" nominal="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="u[5]" valueReference="5" description="Valve command voltage of leg 5, saturated at u_max" causality="input" variability="continuous">
      <Real unit="V" nominal="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="u[6]" valueReference="6" description="Valve command voltage of leg 6, saturated at u_max" causality="input" variability="continuous">
      <Real unit="V" nominal="1.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="F_ext[1]" valueReference="7" description="External force on the platform at its reference point, base frame, component 1" causality="input" variability="continuous">
      <Real unit="N" nominal="100.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="F_ext[2]" valueReference="8" description="External force on the platform at its reference point, base frame, component 2" causality="input" variability="continuous">
      <Real unit="N" nominal="100.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="F_ext[3]" valueReference="9" description="External force on the platform at its reference point, base frame, component 3" causality="input" variability="continuous">
      <Real unit="N" nominal="100.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="M_ext[1]" valueReference="10" description="External moment on the platform about its reference point, base frame, component 1" causality="input" variability="continuous">
      <Real unit="N.m" nominal="10.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="M_ext[2]" valueReference="11" description="External moment on the platform about its reference point, base frame, component 2" causality="input" variability="continuous">
      <Real unit="N.m" nominal="10.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="M_ext[3]" valueReference="12" description="External moment on the platform about its reference point, base frame, component 3" causality="input" variability="continuous">
      <Real unit="N.m" nominal="10.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="leg[1].p_d" valueReference="100" description="Differential chamber pressure p_p - p_n (eq. 60), leg 1" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar" nominal="100000.0"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="leg[1].x_pos" valueReference="101" description="Piston position in its stroke (0 .. d_max - d_min), leg 1" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="leg[1].x_pos_dot" valueReference="102" description="Piston velocity, leg 1" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="leg[1].d" valueReference="103" description="Leg length |A_i B_i| (eq. 13), leg 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.7"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="leg[1].d_dot" valueReference="104" description="Leg extension rate, leg 1" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="der(leg[1].p_d)" valueReference="105" description="Derivative of leg[1].p_d" variability="continuous">
      <Real derivative="13" unit="Pa/s"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="der(leg[1].x_pos)" valueReference="106" description="Derivative of leg[1].x_pos" variability="continuous">
      <Real derivative="14" unit="m/s"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="der(leg[1].x_pos_dot)" valueReference="107" description="Derivative of leg[1].x_pos_dot" variability="continuous">
      <Real derivative="15" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="der(leg[1].d)" valueReference="108" description="Derivative of leg[1].d" variability="continuous">
      <Real derivative="16" unit="m/s"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="der(leg[1].d_dot)" valueReference="109" description="Derivative of leg[1].d_dot" variability="continuous">
      <Real derivative="17" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="leg[2].p_d" valueReference="110" description="Differential chamber pressure p_p - p_n (eq. 60), leg 2" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar" nominal="100000.0"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="leg[2].x_pos" valueReference="111" description="Piston position in its stroke (0 .. d_max - d_min), leg 2" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="leg[2].x_pos_dot" valueReference="112" description="Piston velocity, leg 2" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="leg[2].d" valueReference="113" description="Leg length |A_i B_i| (eq. 13), leg 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.7"/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="leg[2].d_dot" valueReference="114" description="Leg extension rate, leg 2" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="der(leg[2].p_d)" valueReference="115" description="Derivative of leg[2].p_d" variability="continuous">
      <Real derivative="23" unit="Pa/s"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="der(leg[2].x_pos)" valueReference="116" description="Derivative of leg[2].x_pos" variability="continuous">
      <Real derivative="24" unit="m/s"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="der(leg[2].x_pos_dot)" valueReference="117" description="Derivative of leg[2].x_pos_dot" variability="continuous">
      <Real derivative="25" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="der(leg[2].d)" valueReference="118" description="Derivative of leg[2].d" variability="continuous">
      <Real derivative="26" unit="m/s"/>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="der(leg[2].d_dot)" valueReference="119" description="Derivative of leg[2].d_dot" variability="continuous">
      <Real derivative="27" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="leg[3].p_d" valueReference="120" description="Differential chamber pressure p_p - p_n (eq. 60), leg 3" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar" nominal="100000.0"/>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="leg[3].x_pos" valueReference="121" description="Piston position in its stroke (0 .. d_max - d_min), leg 3" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 35 -->
    <ScalarVariable name="leg[3].x_pos_dot" valueReference="122" description="Piston velocity, leg 3" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 36 -->
    <ScalarVariable name="leg[3].d" valueReference="123" description="Leg length |A_i B_i| (eq. 13), leg 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.7"/>
    </ScalarVariable>
    <!-- index 37 -->
    <ScalarVariable name="leg[3].d_dot" valueReference="124" description="Leg extension rate, leg 3" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 38 -->
    <ScalarVariable name="der(leg[3].p_d)" valueReference="125" description="Derivative of leg[3].p_d" variability="continuous">
      <Real derivative="33" unit="Pa/s"/>
    </ScalarVariable>
    <!-- index 39 -->
    <ScalarVariable name="der(leg[3].x_pos)" valueReference="126" description="Derivative of leg[3].x_pos" variability="continuous">
      <Real derivative="34" unit="m/s"/>
    </ScalarVariable>
    <!-- index 40 -->
    <ScalarVariable name="der(leg[3].x_pos_dot)" valueReference="127" description="Derivative of leg[3].x_pos_dot" variability="continuous">
      <Real derivative="35" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 41 -->
    <ScalarVariable name="der(leg[3].d)" valueReference="128" description="Derivative of leg[3].d" variability="continuous">
      <Real derivative="36" unit="m/s"/>
    </ScalarVariable>
    <!-- index 42 -->
    <ScalarVariable name="der(leg[3].d_dot)" valueReference="129" description="Derivative of leg[3].d_dot" variability="continuous">
      <Real derivative="37" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 43 -->
    <ScalarVariable name="leg[4].p_d" valueReference="130" description="Differential chamber pressure p_p - p_n (eq. 60), leg 4" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar" nominal="100000.0"/>
    </ScalarVariable>
    <!-- index 44 -->
    <ScalarVariable name="leg[4].x_pos" valueReference="131" description="Piston position in its stroke (0 .. d_max - d_min), leg 4" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 45 -->
    <ScalarVariable name="leg[4].x_pos_dot" valueReference="132" description="Piston velocity, leg 4" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 46 -->
    <ScalarVariable name="leg[4].d" valueReference="133" description="Leg length |A_i B_i| (eq. 13), leg 4" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.7"/>
    </ScalarVariable>
    <!-- index 47 -->
    <ScalarVariable name="leg[4].d_dot" valueReference="134" description="Leg extension rate, leg 4" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 48 -->
    <ScalarVariable name="der(leg[4].p_d)" valueReference="135" description="Derivative of leg[4].p_d" variability="continuous">
      <Real derivative="43" unit="Pa/s"/>
    </ScalarVariable>
    <!-- index 49 -->
    <ScalarVariable name="der(leg[4].x_pos)" valueReference="136" description="Derivative of leg[4].x_pos" variability="continuous">
      <Real derivative="44" unit="m/s"/>
    </ScalarVariable>
    <!-- index 50 -->
    <ScalarVariable name="der(leg[4].x_pos_dot)" valueReference="137" description="Derivative of leg[4].x_pos_dot" variability="continuous">
      <Real derivative="45" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 51 -->
    <ScalarVariable name="der(leg[4].d)" valueReference="138" description="Derivative of leg[4].d" variability="continuous">
      <Real derivative="46" unit="m/s"/>
    </ScalarVariable>
    <!-- index 52 -->
    <ScalarVariable name="der(leg[4].d_dot)" valueReference="139" description="Derivative of leg[4].d_dot" variability="continuous">
      <Real derivative="47" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 53 -->
    <ScalarVariable name="leg[5].p_d" valueReference="140" description="Differential chamber pressure p_p - p_n (eq. 60), leg 5" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar" nominal="100000.0"/>
    </ScalarVariable>
    <!-- index 54 -->
    <ScalarVariable name="leg[5].x_pos" valueReference="141" description="Piston position in its stroke (0 .. d_max - d_min), leg 5" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 55 -->
    <ScalarVariable name="leg[5].x_pos_dot" valueReference="142" description="Piston velocity, leg 5" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 56 -->
    <ScalarVariable name="leg[5].d" valueReference="143" description="Leg length |A_i B_i| (eq. 13), leg 5" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.7"/>
    </ScalarVariable>
    <!-- index 57 -->
    <ScalarVariable name="leg[5].d_dot" valueReference="144" description="Leg extension rate, leg 5" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 58 -->
    <ScalarVariable name="der(leg[5].p_d)" valueReference="145" description="Derivative of leg[5].p_d" variability="continuous">
      <Real derivative="53" unit="Pa/s"/>
    </ScalarVariable>
    <!-- index 59 -->
    <ScalarVariable name="der(leg[5].x_pos)" valueReference="146" description="Derivative of leg[5].x_pos" variability="continuous">
      <Real derivative="54" unit="m/s"/>
    </ScalarVariable>
    <!-- index 60 -->
    <ScalarVariable name="der(leg[5].x_pos_dot)" valueReference="147" description="Derivative of leg[5].x_pos_dot" variability="continuous">
      <Real derivative="55" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 61 -->
    <ScalarVariable name="der(leg[5].d)" valueReference="148" description="Derivative of leg[5].d" variability="continuous">
      <Real derivative="56" unit="m/s"/>
    </ScalarVariable>
    <!-- index 62 -->
    <ScalarVariable name="der(leg[5].d_dot)" valueReference="149" description="Derivative of leg[5].d_dot" variability="continuous">
      <Real derivative="57" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 63 -->
    <ScalarVariable name="leg[6].p_d" valueReference="150" description="Differential chamber pressure p_p - p_n (eq. 60), leg 6" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar" nominal="100000.0"/>
    </ScalarVariable>
    <!-- index 64 -->
    <ScalarVariable name="leg[6].x_pos" valueReference="151" description="Piston position in its stroke (0 .. d_max - d_min), leg 6" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 65 -->
    <ScalarVariable name="leg[6].x_pos_dot" valueReference="152" description="Piston velocity, leg 6" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 66 -->
    <ScalarVariable name="leg[6].d" valueReference="153" description="Leg length |A_i B_i| (eq. 13), leg 6" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm" nominal="0.7"/>
    </ScalarVariable>
    <!-- index 67 -->
    <ScalarVariable name="leg[6].d_dot" valueReference="154" description="Leg extension rate, leg 6" variability="continuous" initial="calculated">
      <Real unit="m/s" nominal="0.1"/>
    </ScalarVariable>
    <!-- index 68 -->
    <ScalarVariable name="der(leg[6].p_d)" valueReference="155" description="Derivative of leg[6].p_d" variability="continuous">
      <Real derivative="63" unit="Pa/s"/>
    </ScalarVariable>
    <!-- index 69 -->
    <ScalarVariable name="der(leg[6].x_pos)" valueReference="156" description="Derivative of leg[6].x_pos" variability="continuous">
      <Real derivative="64" unit="m/s"/>
    </ScalarVariable>
    <!-- index 70 -->
    <ScalarVariable name="der(leg[6].x_pos_dot)" valueReference="157" description="Derivative of leg[6].x_pos_dot" variability="continuous">
      <Real derivative="65" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 71 -->
    <ScalarVariable name="der(leg[6].d)" valueReference="158" description="Derivative of leg[6].d" variability="continuous">
      <Real derivative="66" unit="m/s"/>
    </ScalarVariable>
    <!-- index 72 -->
    <ScalarVariable name="der(leg[6].d_dot)" valueReference="159" description="Derivative of leg[6].d_dot" variability="continuous">
      <Real derivative="67" unit="m/s2"/>
    </ScalarVariable>
    <!-- index 73 -->
    <ScalarVariable name="pose.x" valueReference="200" description="Platform reference point position x, base frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- index 74 -->
    <ScalarVariable name="pose.y" valueReference="201" description="Platform reference point position y, base frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- index 75 -->
    <ScalarVariable name="pose.z" valueReference="202" description="Platform reference point position z, base frame" causality="output" variability="continuous" initial="calculated">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <!-- index 76 -->
    <ScalarVariable name="pose.alpha" valueReference="203" description="Yaw angle alpha (R = Rz(alpha) Ry(beta) Rx(gamma), eq. 15)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 77 -->
    <ScalarVariable name="pose.beta" valueReference="204" description="Pitch angle beta" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 78 -->
    <ScalarVariable name="pose.gamma" valueReference="205" description="Roll angle gamma" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 79 -->
    <ScalarVariable name="vel[1]" valueReference="206" description="Velocity of the platform reference point, base frame, component 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index 80 -->
    <ScalarVariable name="vel[2]" valueReference="207" description="Velocity of the platform reference point, base frame, component 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index 81 -->
    <ScalarVariable name="vel[3]" valueReference="208" description="Velocity of the platform reference point, base frame, component 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <!-- index 82 -->
    <ScalarVariable name="omega[1]" valueReference="209" description="Angular velocity of the platform, base frame, component 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 83 -->
    <ScalarVariable name="omega[2]" valueReference="210" description="Angular velocity of the platform, base frame, component 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 84 -->
    <ScalarVariable name="omega[3]" valueReference="211" description="Angular velocity of the platform, base frame, component 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <!-- index 85 -->
    <ScalarVariable name="leg[1].F" valueReference="220" description="Rod force (positive pushes the platform away from the base), leg 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 86 -->
    <ScalarVariable name="leg[1].p_p" valueReference="221" description="Pressure in chamber p, leg 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 87 -->
    <ScalarVariable name="leg[1].p_n" valueReference="222" description="Pressure in chamber n, leg 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 88 -->
    <ScalarVariable name="leg[1].theta_A" valueReference="223" description="Base joint angle between the leg and the base normal (eq. 5), leg 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 89 -->
    <ScalarVariable name="leg[1].theta_B" valueReference="224" description="Platform joint angle between the leg and the platform normal (eq. 9), leg 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 90 -->
    <ScalarVariable name="leg[2].F" valueReference="230" description="Rod force (positive pushes the platform away from the base), leg 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 91 -->
    <ScalarVariable name="leg[2].p_p" valueReference="231" description="Pressure in chamber p, leg 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 92 -->
    <ScalarVariable name="leg[2].p_n" valueReference="232" description="Pressure in chamber n, leg 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 93 -->
    <ScalarVariable name="leg[2].theta_A" valueReference="233" description="Base joint angle between the leg and the base normal (eq. 5), leg 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 94 -->
    <ScalarVariable name="leg[2].theta_B" valueReference="234" description="Platform joint angle between the leg and the platform normal (eq. 9), leg 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 95 -->
    <ScalarVariable name="leg[3].F" valueReference="240" description="Rod force (positive pushes the platform away from the base), leg 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 96 -->
    <ScalarVariable name="leg[3].p_p" valueReference="241" description="Pressure in chamber p, leg 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 97 -->
    <ScalarVariable name="leg[3].p_n" valueReference="242" description="Pressure in chamber n, leg 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 98 -->
    <ScalarVariable name="leg[3].theta_A" valueReference="243" description="Base joint angle between the leg and the base normal (eq. 5), leg 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 99 -->
    <ScalarVariable name="leg[3].theta_B" valueReference="244" description="Platform joint angle between the leg and the platform normal (eq. 9), leg 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 100 -->
    <ScalarVariable name="leg[4].F" valueReference="250" description="Rod force (positive pushes the platform away from the base), leg 4" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 101 -->
    <ScalarVariable name="leg[4].p_p" valueReference="251" description="Pressure in chamber p, leg 4" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 102 -->
    <ScalarVariable name="leg[4].p_n" valueReference="252" description="Pressure in chamber n, leg 4" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 103 -->
    <ScalarVariable name="leg[4].theta_A" valueReference="253" description="Base joint angle between the leg and the base normal (eq. 5), leg 4" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 104 -->
    <ScalarVariable name="leg[4].theta_B" valueReference="254" description="Platform joint angle between the leg and the platform normal (eq. 9), leg 4" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 105 -->
    <ScalarVariable name="leg[5].F" valueReference="260" description="Rod force (positive pushes the platform away from the base), leg 5" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 106 -->
    <ScalarVariable name="leg[5].p_p" valueReference="261" description="Pressure in chamber p, leg 5" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 107 -->
    <ScalarVariable name="leg[5].p_n" valueReference="262" description="Pressure in chamber n, leg 5" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 108 -->
    <ScalarVariable name="leg[5].theta_A" valueReference="263" description="Base joint angle between the leg and the base normal (eq. 5), leg 5" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 109 -->
    <ScalarVariable name="leg[5].theta_B" valueReference="264" description="Platform joint angle between the leg and the platform normal (eq. 9), leg 5" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 110 -->
    <ScalarVariable name="leg[6].F" valueReference="270" description="Rod force (positive pushes the platform away from the base), leg 6" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 111 -->
    <ScalarVariable name="leg[6].p_p" valueReference="271" description="Pressure in chamber p, leg 6" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 112 -->
    <ScalarVariable name="leg[6].p_n" valueReference="272" description="Pressure in chamber n, leg 6" causality="output" variability="continuous" initial="calculated">
      <Real unit="Pa" displayUnit="bar"/>
    </ScalarVariable>
    <!-- index 113 -->
    <ScalarVariable name="leg[6].theta_A" valueReference="273" description="Base joint angle between the leg and the base normal (eq. 5), leg 6" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 114 -->
    <ScalarVariable name="leg[6].theta_B" valueReference="274" description="Platform joint angle between the leg and the platform normal (eq. 9), leg 6" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 115 -->
    <ScalarVariable name="r_A" valueReference="300" description="Radius of the base joint circle (eq. 2)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" start="0.5"/>
    </ScalarVariable>
    <!-- index 116 -->
    <ScalarVariable name="r_B" valueReference="301" description="Radius of the platform joint circle (eq. 6)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" start="0.3"/>
    </ScalarVariable>
    <!-- index 117 -->
    <ScalarVariable name="theta_A" valueReference="302" description="Angular separation of a base joint pair (eqs. 3-4)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" start="0.3490658503988659"/>
    </ScalarVariable>
    <!-- index 118 -->
    <ScalarVariable name="theta_B" valueReference="303" description="Angular separation of a platform joint pair (eqs. 7-8)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" start="1.7453292519943295"/>
    </ScalarVariable>
    <!-- index 119 -->
    <ScalarVariable name="m" valueReference="304" description="Platform mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" start="50.0"/>
    </ScalarVariable>
    <!-- index 120 -->
    <ScalarVariable name="I_xx" valueReference="305" description="Platform moment of inertia about its c.g., platform x axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" start="2.0"/>
    </ScalarVariable>
    <!-- index 121 -->
    <ScalarVariable name="I_yy" valueReference="306" description="Platform moment of inertia about its c.g., platform y axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" start="2.0"/>
    </ScalarVariable>
    <!-- index 122 -->
    <ScalarVariable name="I_zz" valueReference="307" description="Platform moment of inertia about its c.g., platform z axis" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" start="3.5"/>
    </ScalarVariable>
    <!-- index 123 -->
    <ScalarVariable name="c_B[1]" valueReference="308" description="c.g. offset from the platform reference point, platform frame, x" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" start="0.0"/>
    </ScalarVariable>
    <!-- index 124 -->
    <ScalarVariable name="c_B[2]" valueReference="309" description="c.g. offset from the platform reference point, platform frame, y" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" start="0.0"/>
    </ScalarVariable>
    <!-- index 125 -->
    <ScalarVariable name="c_B[3]" valueReference="310" description="c.g. offset from the platform reference point, platform frame, z" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" start="0.0"/>
    </ScalarVariable>
    <!-- index 126 -->
    <ScalarVariable name="g" valueReference="311" description="Gravitational acceleration (eq. 41; the paper's 8.9 is a typo)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <!-- index 127 -->
    <ScalarVariable name="A_pn" valueReference="312" description="Piston area, both chambers (double-rod cylinder, eq. 60)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m2" start="0.0012566370614359172"/>
    </ScalarVariable>
    <!-- index 128 -->
    <ScalarVariable name="M_p" valueReference="313" description="Piston (and rod) mass" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" start="1.0"/>
    </ScalarVariable>
    <!-- index 129 -->
    <ScalarVariable name="d_min" valueReference="314" description="Leg length at x_pos = 0 (eq. 13)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" start="0.55"/>
    </ScalarVariable>
    <!-- index 130 -->
    <ScalarVariable name="d_max" valueReference="315" description="Leg length at full stroke (eq. 13)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" start="0.85"/>
    </ScalarVariable>
    <!-- index 131 -->
    <ScalarVariable name="V_0p" valueReference="316" description="Dead volume of chamber p" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m3" start="2e-05"/>
    </ScalarVariable>
    <!-- index 132 -->
    <ScalarVariable name="V_0n" valueReference="317" description="Dead volume of chamber n" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m3" start="2e-05"/>
    </ScalarVariable>
    <!-- index 133 -->
    <ScalarVariable name="p_m" valueReference="318" description="Mean chamber pressure: p_p = p_m + p_d/2, p_n = p_m - p_d/2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" displayUnit="bar" start="400000.0"/>
    </ScalarVariable>
    <!-- index 134 -->
    <ScalarVariable name="gamma1" valueReference="319" description="Ratio of specific heats of air (eqs. 53-54)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" start="1.4"/>
    </ScalarVariable>
    <!-- index 135 -->
    <ScalarVariable name="R_g" valueReference="320" description="Specific gas constant of air (eqs. 53-54)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="J/(kg.K)" start="287.0"/>
    </ScalarVariable>
    <!-- index 136 -->
    <ScalarVariable name="T_s" valueReference="321" description="Supply air temperature (eqs. 53-54)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" start="293.0"/>
    </ScalarVariable>
    <!-- index 137 -->
    <ScalarVariable name="k_v" valueReference="322" description="Valve flow gain: mass flow per volt of command (eqs. 53-54)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/(s.V)" start="0.0005"/>
    </ScalarVariable>
    <!-- index 138 -->
    <ScalarVariable name="u_max" valueReference="323" description="Valve command saturation" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" start="10.0"/>
    </ScalarVariable>
    <!-- index 139 -->
    <ScalarVariable name="b" valueReference="324" description="Viscous friction coefficient (eq. 49)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" start="50.0"/>
    </ScalarVariable>
    <!-- index 140 -->
    <ScalarVariable name="F_c0" valueReference="325" description="Coulomb friction force (eq. 50)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" start="20.0"/>
    </ScalarVariable>
    <!-- index 141 -->
    <ScalarVariable name="F_s0" valueReference="326" description="Static (breakaway) friction force (eq. 51)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" start="30.0"/>
    </ScalarVariable>
    <!-- index 142 -->
    <ScalarVariable name="v_s" valueReference="327" description="Stribeck velocity of the smooth friction model" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0.01"/>
    </ScalarVariable>
    <!-- index 143 -->
    <ScalarVariable name="v_eps" valueReference="328" description="Regularisation velocity of the smooth friction model (tanh scale)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" start="0.001"/>
    </ScalarVariable>
    <!-- index 144 -->
    <ScalarVariable name="k_rod" valueReference="329" description="Stiffness of rod and joints between piston and platform" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" start="2000000.0"/>
    </ScalarVariable>
    <!-- index 145 -->
    <ScalarVariable name="c_rod" valueReference="330" description="Damping of rod and joints between piston and platform" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" start="2000.0"/>
    </ScalarVariable>
    <!-- index 146 -->
    <ScalarVariable name="k_stop" valueReference="331" description="Stiffness of the end-stop contact at either end of the stroke" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N/m" start="10000000.0"/>
    </ScalarVariable>
    <!-- index 147 -->
    <ScalarVariable name="c_stop" valueReference="332" description="Damping of the end-stop contact" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.s/m" start="2000.0"/>
    </ScalarVariable>
    <!-- index 148 -->
    <ScalarVariable name="theta_A_max" valueReference="333" description="Maximum base joint angle (eq. 5); beyond it a warning is logged" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" start="0.8726646259971648"/>
    </ScalarVariable>
    <!-- index 149 -->
    <ScalarVariable name="theta_B_max" valueReference="334" description="Maximum platform joint angle (eq. 9); beyond it a warning is logged" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" start="0.8726646259971648"/>
    </ScalarVariable>
    <!-- index 150 -->
    <ScalarVariable name="pose0.x" valueReference="335" description="Initial platform position x (base frame)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" start="0.0"/>
    </ScalarVariable>
    <!-- index 151 -->
    <ScalarVariable name="pose0.y" valueReference="336" description="Initial platform position y (base frame)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" start="0.0"/>
    </ScalarVariable>
    <!-- index 152 -->
    <ScalarVariable name="pose0.z" valueReference="337" description="Initial platform position z (base frame)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" displayUnit="mm" start="0.6"/>
    </ScalarVariable>
    <!-- index 153 -->
    <ScalarVariable name="pose0.alpha" valueReference="338" description="Initial yaw angle alpha (R = Rz(alpha) Ry(beta) Rx(gamma), eq. 15)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" start="0.0"/>
    </ScalarVariable>
    <!-- index 154 -->
    <ScalarVariable name="pose0.beta" valueReference="339" description="Initial pitch angle beta" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" start="0.0"/>
    </ScalarVariable>
    <!-- index 155 -->
    <ScalarVariable name="pose0.gamma" valueReference="340" description="Initial roll angle gamma" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" start="0.0"/>
    </ScalarVariable>
    <!-- index 156 -->
    <ScalarVariable name="frictionModel" valueReference="341" description="Friction model: 1 = smooth (tanh-regularised, Stribeck peak), 2 = exact stick-slip with state events (eqs. 49-52)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="2" start="2"/>
    </ScalarVariable>
    <!-- index 157 -->
    <ScalarVariable name="leg[1].stuck" valueReference="225" description="Piston of leg 1 is stuck (static friction holds it; frictionModel = 2)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 158 -->
    <ScalarVariable name="leg[2].stuck" valueReference="235" description="Piston of leg 2 is stuck (static friction holds it; frictionModel = 2)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 159 -->
    <ScalarVariable name="leg[3].stuck" valueReference="245" description="Piston of leg 3 is stuck (static friction holds it; frictionModel = 2)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 160 -->
    <ScalarVariable name="leg[4].stuck" valueReference="255" description="Piston of leg 4 is stuck (static friction holds it; frictionModel = 2)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 161 -->
    <ScalarVariable name="leg[5].stuck" valueReference="265" description="Piston of leg 5 is stuck (static friction holds it; frictionModel = 2)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 162 -->
    <ScalarVariable name="leg[6].stuck" valueReference="275" description="Piston of leg 6 is stuck (static friction holds it; frictionModel = 2)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <!-- index 163 -->
    <ScalarVariable name="leg[1].F_fr" valueReference="226" description="Seal friction force on the piston of leg 1, opposing positive x_pos_dot (stuck: the static friction that balances the applied force)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 164 -->
    <ScalarVariable name="leg[2].F_fr" valueReference="236" description="Seal friction force on the piston of leg 2, opposing positive x_pos_dot (stuck: the static friction that balances the applied force)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 165 -->
    <ScalarVariable name="leg[3].F_fr" valueReference="246" description="Seal friction force on the piston of leg 3, opposing positive x_pos_dot (stuck: the static friction that balances the applied force)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 166 -->
    <ScalarVariable name="leg[4].F_fr" valueReference="256" description="Seal friction force on the piston of leg 4, opposing positive x_pos_dot (stuck: the static friction that balances the applied force)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 167 -->
    <ScalarVariable name="leg[5].F_fr" valueReference="266" description="Seal friction force on the piston of leg 5, opposing positive x_pos_dot (stuck: the static friction that balances the applied force)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 168 -->
    <ScalarVariable name="leg[6].F_fr" valueReference="276" description="Seal friction force on the piston of leg 6, opposing positive x_pos_dot (stuck: the static friction that balances the applied force)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <!-- index 169 -->
    <ScalarVariable name="cs.rtol" valueReference="350" description="Co-Simulation: relative tolerance of the embedded solver" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="1e-14" max="0.1" start="1e-06"/>
    </ScalarVariable>
    <!-- index 170 -->
    <ScalarVariable name="cs.atol" valueReference="351" description="Co-Simulation: absolute tolerance of the embedded solver, per unit of a state's nominal value (atol_k = cs.atol * nominal_k)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="1e-14" max="0.1" start="1e-06"/>
    </ScalarVariable>
    <!-- index 171 -->
    <ScalarVariable name="cs.h_max" valueReference="352" description="Co-Simulation: largest internal step of the embedded solver (0: unlimited)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" min="0.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 172 -->
    <ScalarVariable name="valveModel" valueReference="342" description="Valve model: 1 = the paper's ideal flow source k_v u (eqs. 53-54 as printed), 2 = physical 5/3 proportional valve with ISO 6358 orifices (docs/model.md 8)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="2" start="2"/>
    </ScalarVariable>
    <!-- index 173 -->
    <ScalarVariable name="p_s" valueReference="360" description="Supply pressure, absolute (valveModel = 2)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" displayUnit="bar" start="700000.0"/>
    </ScalarVariable>
    <!-- index 174 -->
    <ScalarVariable name="p_atm" valueReference="361" description="Ambient (exhaust) pressure, absolute" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Pa" displayUnit="bar" start="100000.0"/>
    </ScalarVariable>
    <!-- index 175 -->
    <ScalarVariable name="C_v" valueReference="362" description="Sonic conductance of each valve path at full opening, ISO 6358 (default: the small-signal gain of k_v at the home pose, docs/model.md 8.3)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m3/(s.Pa)" start="8.0817117e-09"/>
    </ScalarVariable>
    <!-- index 176 -->
    <ScalarVariable name="b_cr" valueReference="363" description="Critical pressure ratio of the valve, ISO 6358" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" start="0.3"/>
    </ScalarVariable>
    <!-- index 177 -->
    <ScalarVariable name="r_lam" valueReference="364" description="Pressure ratio above which the valve flow is laminar (linear in the pressure drop)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" start="0.999"/>
    </ScalarVariable>
    <!-- index 178 -->
    <ScalarVariable name="rho_0" valueReference="365" description="Reference density of air, ISO 8778" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/m3" start="1.185"/>
    </ScalarVariable>
    <!-- index 179 -->
    <ScalarVariable name="T_0" valueReference="366" description="Reference temperature, ISO 8778" causality="parameter" variability="fixed" initial="exact">
      <Real unit="K" start="293.15"/>
    </ScalarVariable>
    <!-- index 180 -->
    <ScalarVariable name="leg[1].mdot_p" valueReference="227" description="Valve mass flow into chamber p of leg 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 181 -->
    <ScalarVariable name="leg[1].mdot_n" valueReference="228" description="Valve mass flow into chamber n of leg 1" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 182 -->
    <ScalarVariable name="leg[2].mdot_p" valueReference="237" description="Valve mass flow into chamber p of leg 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 183 -->
    <ScalarVariable name="leg[2].mdot_n" valueReference="238" description="Valve mass flow into chamber n of leg 2" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 184 -->
    <ScalarVariable name="leg[3].mdot_p" valueReference="247" description="Valve mass flow into chamber p of leg 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 185 -->
    <ScalarVariable name="leg[3].mdot_n" valueReference="248" description="Valve mass flow into chamber n of leg 3" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 186 -->
    <ScalarVariable name="leg[4].mdot_p" valueReference="257" description="Valve mass flow into chamber p of leg 4" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 187 -->
    <ScalarVariable name="leg[4].mdot_n" valueReference="258" description="Valve mass flow into chamber n of leg 4" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 188 -->
    <ScalarVariable name="leg[5].mdot_p" valueReference="267" description="Valve mass flow into chamber p of leg 5" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 189 -->
    <ScalarVariable name="leg[5].mdot_n" valueReference="268" description="Valve mass flow into chamber n of leg 5" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 190 -->
    <ScalarVariable name="leg[6].mdot_p" valueReference="277" description="Valve mass flow into chamber p of leg 6" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 191 -->
    <ScalarVariable name="leg[6].mdot_n" valueReference="278" description="Valve mass flow into chamber n of leg 6" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 192 -->
    <ScalarVariable name="mdot_supply" valueReference="212" description="Total mass flow drawn from the supply by the six valves (air consumption)" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <!-- index 193 -->
    <ScalarVariable name="cs.method" valueReference="353" description="Co-Simulation: integration method of fmi2DoStep (auto, explicit, implicit, bdf)" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="CSMethod" start="1"/>
    </ScalarVariable>
    <!-- index 194 -->
    <ScalarVariable name="cs.methodNumber" valueReference="354" description="Co-Simulation: cs.method as an Integer (1 auto, 2 explicit, 3 implicit, 4 bdf), for masters that ignore Enumeration variables (libcosim); setting either sets both" causality="parameter" variability="tunable" initial="exact">
      <Integer start="1" min="1" max="4"/>
    </ScalarVariable>
    <!-- index 195 -->
    <ScalarVariable name="k_joint" valueReference="343" description="Stiffness of a joint's cone-limit stop, on the excess angle beyond theta_A_max or theta_B_max (docs/model.md 6.1; 5.73e5 N.m/rad = 1e4 N.m/deg)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/rad" start="572957.7951308232"/>
    </ScalarVariable>
    <!-- index 196 -->
    <ScalarVariable name="c_joint" valueReference="344" description="Damping of a joint's cone-limit stop, on the excess angle's rate (docs/model.md 6.1; 573 N.m.s/rad = 10 N.m/(deg/s))" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" start="572.9577951308232"/>
    </ScalarVariable>
    <!-- index 197 -->
    <ScalarVariable name="jointModel" valueReference="345" description="Joint limits: 1 = free (theta_A_max, theta_B_max only warned about), 2 = cone-limit stops at each joint, a compliant contact with state events (docs/model.md 6.1)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="2" start="2"/>
    </ScalarVariable>
    <!-- index 198 -->
    <ScalarVariable name="leg[1].M_A" valueReference="280" description="Moment of the base joint's stop on leg 1 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_A_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 199 -->
    <ScalarVariable name="leg[1].M_B" valueReference="290" description="Moment of the platform joint's stop on leg 1 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_B_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 200 -->
    <ScalarVariable name="leg[2].M_A" valueReference="281" description="Moment of the base joint's stop on leg 2 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_A_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 201 -->
    <ScalarVariable name="leg[2].M_B" valueReference="291" description="Moment of the platform joint's stop on leg 2 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_B_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 202 -->
    <ScalarVariable name="leg[3].M_A" valueReference="282" description="Moment of the base joint's stop on leg 3 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_A_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 203 -->
    <ScalarVariable name="leg[3].M_B" valueReference="292" description="Moment of the platform joint's stop on leg 3 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_B_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 204 -->
    <ScalarVariable name="leg[4].M_A" valueReference="283" description="Moment of the base joint's stop on leg 4 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_A_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 205 -->
    <ScalarVariable name="leg[4].M_B" valueReference="293" description="Moment of the platform joint's stop on leg 4 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_B_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 206 -->
    <ScalarVariable name="leg[5].M_A" valueReference="284" description="Moment of the base joint's stop on leg 5 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_A_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 207 -->
    <ScalarVariable name="leg[5].M_B" valueReference="294" description="Moment of the platform joint's stop on leg 5 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_B_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 208 -->
    <ScalarVariable name="leg[6].M_A" valueReference="285" description="Moment of the base joint's stop on leg 6 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_A_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 209 -->
    <ScalarVariable name="leg[6].M_B" valueReference="295" description="Moment of the platform joint's stop on leg 6 (docs/model.md 6.1): k_joint e + c_joint e_dot on the excess angle beyond theta_B_max, 0 out of contact" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="16" dependencies="16" dependenciesKind="dependent"/>
      <Unknown index="26" dependencies="26" dependenciesKind="dependent"/>
      <Unknown index="36" dependencies="36" dependenciesKind="dependent"/>
      <Unknown index="46" dependencies="46" dependenciesKind="dependent"/>
      <Unknown index="56" dependencies="56" dependenciesKind="dependent"/>
      <Unknown index="66" dependencies="66" dependenciesKind="dependent"/>
      <Unknown index="73" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="74" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="75" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="76" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="77" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="78" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="79" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="80" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="81" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="82" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="83" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="84" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="85" dependencies="14 15 16 17" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="86" dependencies="13" dependenciesKind="dependent"/>
      <Unknown index="87" dependencies="13" dependenciesKind="dependent"/>
      <Unknown index="88" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="89" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="90" dependencies="24 25 26 27" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="91" dependencies="23" dependenciesKind="dependent"/>
      <Unknown index="92" dependencies="23" dependenciesKind="dependent"/>
      <Unknown index="93" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="94" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="95" dependencies="34 35 36 37" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="96" dependencies="33" dependenciesKind="dependent"/>
      <Unknown index="97" dependencies="33" dependenciesKind="dependent"/>
      <Unknown index="98" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="99" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="100" dependencies="44 45 46 47" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="101" dependencies="43" dependenciesKind="dependent"/>
      <Unknown index="102" dependencies="43" dependenciesKind="dependent"/>
      <Unknown index="103" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="104" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="105" dependencies="54 55 56 57" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="106" dependencies="53" dependenciesKind="dependent"/>
      <Unknown index="107" dependencies="53" dependenciesKind="dependent"/>
      <Unknown index="108" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="109" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="110" dependencies="64 65 66 67" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="111" dependencies="63" dependenciesKind="dependent"/>
      <Unknown index="112" dependencies="63" dependenciesKind="dependent"/>
      <Unknown index="113" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="114" dependencies="16 26 36 46 56 66" dependenciesKind="dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="157" dependencies=""/>
      <Unknown index="158" dependencies=""/>
      <Unknown index="159" dependencies=""/>
      <Unknown index="160" dependencies=""/>
      <Unknown index="161" dependencies=""/>
      <Unknown index="162" dependencies=""/>
      <Unknown index="163" dependencies="13 14 15 16 17" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="164" dependencies="23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="165" dependencies="33 34 35 36 37" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="166" dependencies="43 44 45 46 47" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="167" dependencies="53 54 55 56 57" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="168" dependencies="63 64 65 66 67" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="180" dependencies="1 13" dependenciesKind="dependent dependent"/>
      <Unknown index="181" dependencies="1 13" dependenciesKind="dependent dependent"/>
      <Unknown index="182" dependencies="2 23" dependenciesKind="dependent dependent"/>
      <Unknown index="183" dependencies="2 23" dependenciesKind="dependent dependent"/>
      <Unknown index="184" dependencies="3 33" dependenciesKind="dependent dependent"/>
      <Unknown index="185" dependencies="3 33" dependenciesKind="dependent dependent"/>
      <Unknown index="186" dependencies="4 43" dependenciesKind="dependent dependent"/>
      <Unknown index="187" dependencies="4 43" dependenciesKind="dependent dependent"/>
      <Unknown index="188" dependencies="5 53" dependenciesKind="dependent dependent"/>
      <Unknown index="189" dependencies="5 53" dependenciesKind="dependent dependent"/>
      <Unknown index="190" dependencies="6 63" dependenciesKind="dependent dependent"/>
      <Unknown index="191" dependencies="6 63" dependenciesKind="dependent dependent"/>
      <Unknown index="192" dependencies="1 2 3 4 5 6 13 23 33 43 53 63" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="198" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="199" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="200" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="201" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="202" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="203" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="204" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="205" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="206" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="207" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="208" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="209" dependencies="16 17 26 27 36 37 46 47 56 57 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
    </Outputs>
    <Derivatives>
      <Unknown index="18" dependencies="1 13 14 15" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="19" dependencies="15" dependenciesKind="dependent"/>
      <Unknown index="20" dependencies="13 14 15 16 17" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="21" dependencies="17" dependenciesKind="dependent"/>
      <Unknown index="22" dependencies="7 8 9 10 11 12 14 15 16 17 24 25 26 27 34 35 36 37 44 45 46 47 54 55 56 57 64 65 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="28" dependencies="2 23 24 25" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="29" dependencies="25" dependenciesKind="dependent"/>
      <Unknown index="30" dependencies="23 24 25 26 27" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="31" dependencies="27" dependenciesKind="dependent"/>
      <Unknown index="32" dependencies="7 8 9 10 11 12 14 15 16 17 24 25 26 27 34 35 36 37 44 45 46 47 54 55 56 57 64 65 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="38" dependencies="3 33 34 35" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="39" dependencies="35" dependenciesKind="dependent"/>
      <Unknown index="40" dependencies="33 34 35 36 37" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="41" dependencies="37" dependenciesKind="dependent"/>
      <Unknown index="42" dependencies="7 8 9 10 11 12 14 15 16 17 24 25 26 27 34 35 36 37 44 45 46 47 54 55 56 57 64 65 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="48" dependencies="4 43 44 45" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="49" dependencies="45" dependenciesKind="dependent"/>
      <Unknown index="50" dependencies="43 44 45 46 47" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="51" dependencies="47" dependenciesKind="dependent"/>
      <Unknown index="52" dependencies="7 8 9 10 11 12 14 15 16 17 24 25 26 27 34 35 36 37 44 45 46 47 54 55 56 57 64 65 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="58" dependencies="5 53 54 55" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="59" dependencies="55" dependenciesKind="dependent"/>
      <Unknown index="60" dependencies="53 54 55 56 57" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="61" dependencies="57" dependenciesKind="dependent"/>
      <Unknown index="62" dependencies="7 8 9 10 11 12 14 15 16 17 24 25 26 27 34 35 36 37 44 45 46 47 54 55 56 57 64 65 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
      <Unknown index="68" dependencies="6 63 64 65" dependenciesKind="dependent dependent dependent dependent"/>
      <Unknown index="69" dependencies="65" dependenciesKind="dependent"/>
      <Unknown index="70" dependencies="63 64 65 66 67" dependenciesKind="dependent dependent dependent dependent dependent"/>
      <Unknown index="71" dependencies="67" dependenciesKind="dependent"/>
      <Unknown index="72" dependencies="7 8 9 10 11 12 14 15 16 17 24 25 26 27 34 35 36 37 44 45 46 47 54 55 56 57 64 65 66 67" dependenciesKind="dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent dependent"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="13"/>
      <Unknown index="14"/>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
      <Unknown index="30"/>
      <Unknown index="31"/>
      <Unknown index="32"/>
      <Unknown index="33"/>
      <Unknown index="34"/>
      <Unknown index="35"/>
      <Unknown index="36"/>
      <Unknown index="37"/>
      <Unknown index="38"/>
      <Unknown index="39"/>
      <Unknown index="40"/>
      <Unknown index="41"/>
      <Unknown index="42"/>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
      <Unknown index="63"/>
      <Unknown index="64"/>
      <Unknown index="65"/>
      <Unknown index="66"/>
      <Unknown index="67"/>
      <Unknown index="68"/>
      <Unknown index="69"/>
      <Unknown index="70"/>
      <Unknown index="71"/>
      <Unknown index="72"/>
      <Unknown index="73"/>
      <Unknown index="74"/>
      <Unknown index="75"/>
      <Unknown index="76"/>
      <Unknown index="77"/>
      <Unknown index="78"/>
      <Unknown index="79"/>
      <Unknown index="80"/>
      <Unknown index="81"/>
      <Unknown index="82"/>
      <Unknown index="83"/>
      <Unknown index="84"/>
      <Unknown index="85"/>
      <Unknown index="86"/>
      <Unknown index="87"/>
      <Unknown index="88"/>
      <Unknown index="89"/>
      <Unknown index="90"/>
      <Unknown index="91"/>
      <Unknown index="92"/>
      <Unknown index="93"/>
      <Unknown index="94"/>
      <Unknown index="95"/>
      <Unknown index="96"/>
      <Unknown index="97"/>
      <Unknown index="98"/>
      <Unknown index="99"/>
      <Unknown index="100"/>
      <Unknown index="101"/>
      <Unknown index="102"/>
      <Unknown index="103"/>
      <Unknown index="104"/>
      <Unknown index="105"/>
      <Unknown index="106"/>
      <Unknown index="107"/>
      <Unknown index="108"/>
      <Unknown index="109"/>
      <Unknown index="110"/>
      <Unknown index="111"/>
      <Unknown index="112"/>
      <Unknown index="113"/>
      <Unknown index="114"/>
      <Unknown index="157"/>
      <Unknown index="158"/>
      <Unknown index="159"/>
      <Unknown index="160"/>
      <Unknown index="161"/>
      <Unknown index="162"/>
      <Unknown index="163"/>
      <Unknown index="164"/>
      <Unknown index="165"/>
      <Unknown index="166"/>
      <Unknown index="167"/>
      <Unknown index="168"/>
      <Unknown index="180"/>
      <Unknown index="181"/>
      <Unknown index="182"/>
      <Unknown index="183"/>
      <Unknown index="184"/>
      <Unknown index="185"/>
      <Unknown index="186"/>
      <Unknown index="187"/>
      <Unknown index="188"/>
      <Unknown index="189"/>
      <Unknown index="190"/>
      <Unknown index="191"/>
      <Unknown index="192"/>
      <Unknown index="198"/>
      <Unknown index="199"/>
      <Unknown index="200"/>
      <Unknown index="201"/>
      <Unknown index="202"/>
      <Unknown index="203"/>
      <Unknown index="204"/>
      <Unknown index="205"/>
      <Unknown index="206"/>
      <Unknown index="207"/>
      <Unknown index="208"/>
      <Unknown index="209"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
