<PlusConfiguration version="2.1">

  <Segmentation
    ApproximateSpacingMmPerPixel="0.21"
    MorphologicalOpeningCircleRadiusMm="0.55"
    MorphologicalOpeningBarSizeMm="2.0"
    ClipRectangleOrigin="68 145" 
    ClipRectangleSize="390 300" 
    MaxLinePairDistanceErrorPercent="20.0"
    MaxAngleDifferenceDegrees="11"
    MinThetaDegrees="-70"
    MaxThetaDegrees="70"
    MaxLineShiftMm="10.0"
    AngleToleranceDegrees="11"
    ThresholdImagePercent="10.0"
    CollinearPointsMaxDistanceFromLineMm="1.11"
    UseOriginalImageIntensityForDotIntensityScore="FALSE"
    NumberOfMaximumFiducialPointCandidates="50" />

  <CoordinateDefinitions>
    <Transform From="TemplateHolder" To="TemplateHome" Matrix=" 1 0 0 5    0 1 0 63.5   0 0 1 0   0 0 0 1" Date="2011.12.07 11:39:00" Error="0.0" />
    <Transform From="TemplateHolder" To="Phantom" Matrix=" 1 0 0 5    0 1 0 63.5   0 0 1 0   0 0 0 1" Date="2011.12.07 11:39:00" Error="0.0" />
  </CoordinateDefinitions> 
  
  <PhantomDefinition>
    <Description
      Name="iCAL"
      Type="Multi-N"
      Version="1.0"
      WiringVersion="1.0"
      Institution="Queen's University PerkLab" />    
    <Geometry>
      <!-- Phantom origin is the inner end of the hole that is on the side of the templete holder, on the side of the triangle shaped hole on the inner part, and closest to the probe -->
      <Pattern Type="NWire">
        <Wire Id="1" Name="Wire1" EndPointFront="49.86 54.385 62.05" EndPointBack="49.86 54.385 142.05" />
        <Wire Id="2" Name="Wire2" EndPointFront="39.86 54.385 62.05" EndPointBack="19.86 54.385 142.05" />
        <Wire Id="3" Name="Wire3" EndPointFront="9.86 54.385 62.05" EndPointBack="9.86 54.385 142.05" />
      </Pattern>
      <Pattern Type="NWire">
        <Wire Id="4" Name="Wire4" EndPointFront="49.86 34.385 62.05" EndPointBack="49.86 34.385 142.05" />
        <Wire Id="5" Name="Wire5" EndPointFront="19.86 34.385 62.05" EndPointBack="39.86 34.385 142.05" />
        <Wire Id="6" Name="Wire6" EndPointFront="9.86 34.385 62.05" EndPointBack="9.86 34.385 142.05" />
      </Pattern>
      <Landmarks>
        <Landmark Name="?" Position="0.0 0.0 0.0" />
      </Landmarks>
    </Geometry>
  </PhantomDefinition>

</PlusConfiguration>
