<!-- The fcal3 phantom as PLUS defines it: the PhantomDefinition and Segmentation elements of PLUS's
     ConfigFiles/PlusDeviceSet_fCal_Ultrasonix_L14-5_Ascension3DG_3.0.xml (PlusLibData, BSD-3-Clause: LICENSE beside this file), unchanged. -->
<PlusConfiguration version="2.1">
  <Segmentation
    ApproximateSpacingMmPerPixel="0.078"
    MorphologicalOpeningCircleRadiusMm="0.27"
    MorphologicalOpeningBarSizeMm="2.0"
    ClipRectangleOrigin="27 27" 
    ClipRectangleSize="766 562" 
    MaxLinePairDistanceErrorPercent="10"
    AngleToleranceDegrees="10"
    MaxAngleDifferenceDegrees="10"
    MinThetaDegrees="-70"
    MaxThetaDegrees="70"
    MaxLineShiftMm="10.0"
    ThresholdImagePercent="10"
    CollinearPointsMaxDistanceFromLineMm="0.6"
    UseOriginalImageIntensityForDotIntensityScore="FALSE"
    NumberOfMaximumFiducialPointCandidates="20" />
  <PhantomDefinition>
    <Description
      Name="fCAL"
      Type="Triple-N"
      Version="3.0"
      WiringVersion="1.0"
      Institution="Queen's University PerkLab" />
    <Geometry>      
      <Pattern Type="NWire">
        <Wire Name="7:G6_g6" EndPointFront="20.0 0.0 -20.0" EndPointBack="20.0 40.0 -20.0" />
        <Wire Name="8:J6_g6" EndPointFront="50.0 0.0 -20.0" EndPointBack="20.0 40.0 -20.0" />
        <Wire Name="9:J6_j6" EndPointFront="50.0 0.0 -20.0" EndPointBack="50.0 40.0 -20.0" />
      </Pattern>
      <Pattern Type="NWire">
        <Wire Name="4:G7_g7" EndPointFront="20.0 0.0 -30.0" EndPointBack="20.0 40.0 -30.0" />
        <Wire Name="5:G7_j7" EndPointFront="20.0 0.0 -30.0" EndPointBack="50.0 40.0 -30.0" />
        <Wire Name="6:J7_j7" EndPointFront="50.0 0.0 -30.0" EndPointBack="50.0 40.0 -30.0" />
      </Pattern>
      <Pattern Type="NWire">
        <Wire Name="1:H8_h8" EndPointFront="30.0 0.0 -40.0" EndPointBack="30.0 40.0 -40.0" />
        <Wire Name="2:J8_h8" EndPointFront="50.0 0.0 -40.0" EndPointBack="30.0 40.0 -40.0" />
        <Wire Name="3:J8_j8" EndPointFront="50.0 0.0 -40.0" EndPointBack="50.0 40.0 -40.0" />
      </Pattern>
      <Landmarks>
        <Landmark Name="#1" Position="145.5 -5.0 15.5"/>
        <Landmark Name="#2" Position="145.5 -5.0 -39.5"/>
        <Landmark Name="#3" Position="145.1 -5.0 -114.5"/>
        <Landmark Name="#4" Position="145.1 45.0 20.5"/>
        <Landmark Name="#5" Position="145.1 45.0 -9.5"/>
        <Landmark Name="#6" Position="145.1 45.0 -114.5"/>
        <Landmark Name="#7" Position="-73.0 45.0 20.5"/>
        <Landmark Name="#8" Position="-73.0 45.0 -9.5"/>
        <Landmark Name="#9" Position="-73.0 45.0 -114.5"/>
        <Landmark Name="#10" Position="-73.0 -5.0 20.5"/>
        <Landmark Name="#11" Position="-73.0 -5.0 -39.5"/>
        <Landmark Name="#12" Position="-73.4 -5.0 -104.5"/>
      </Landmarks>
    </Geometry>
  </PhantomDefinition>
</PlusConfiguration>
