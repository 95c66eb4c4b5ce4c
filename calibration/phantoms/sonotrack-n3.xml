<!-- sonotrack's own N-wire phantom, in PLUS's device-set format so PLUS's fCal reads it too.
     Three N-wires of 0.3 mm nylon line 10 mm apart in depth, sized for the holder's linear probe
     (38 mm aperture, 40 mm depth): each N spans 24 mm across the beam and 30 mm along the wires,
     the diagonals alternating so that no two layers look alike. The frame: x across the wires,
     y along them (front wall at y = 0), z down into the water bath from the phantom's top. Hold
     the probe with its marked side toward the x = 24 mm wires: PLUS's segmentation numbers each
     N's wires from the image's right and the N-wires from the top. The
     segmentation settings are for 0.15 mm pixels (256 px over 38 mm). -->
<PlusConfiguration version="2.1">
  <Segmentation
    ApproximateSpacingMmPerPixel="0.15"
    MorphologicalOpeningCircleRadiusMm="0.45"
    MorphologicalOpeningBarSizeMm="2.0"
    ClipRectangleOrigin="4 4"
    ClipRectangleSize="248 248"
    MaxLinePairDistanceErrorPercent="10"
    AngleToleranceDegrees="10"
    MaxAngleDifferenceDegrees="10"
    MinThetaDegrees="-70"
    MaxThetaDegrees="70"
    MaxLineShiftMm="10.0"
    ThresholdImagePercent="10"
    CollinearPointsMaxDistanceFromLineMm="0.8"
    UseOriginalImageIntensityForDotIntensityScore="FALSE"
    NumberOfMaximumFiducialPointCandidates="20" />
  <PhantomDefinition>
    <Description
      Name="sonotrack-n3"
      Type="Triple-N"
      Version="1.0"
      WiringVersion="1.0"
      Institution="sonotrack" />
    <Geometry>
      <Pattern Type="NWire">
        <Wire Name="1:A1_a1" EndPointFront="0.0 0.0 10.0" EndPointBack="0.0 30.0 10.0" />
        <Wire Name="2:B1_c1" EndPointFront="4.0 0.0 10.0" EndPointBack="20.0 30.0 10.0" />
        <Wire Name="3:D1_d1" EndPointFront="24.0 0.0 10.0" EndPointBack="24.0 30.0 10.0" />
      </Pattern>
      <Pattern Type="NWire">
        <Wire Name="4:A2_a2" EndPointFront="0.0 0.0 20.0" EndPointBack="0.0 30.0 20.0" />
        <Wire Name="5:C2_b2" EndPointFront="20.0 0.0 20.0" EndPointBack="4.0 30.0 20.0" />
        <Wire Name="6:D2_d2" EndPointFront="24.0 0.0 20.0" EndPointBack="24.0 30.0 20.0" />
      </Pattern>
      <Pattern Type="NWire">
        <Wire Name="7:A3_a3" EndPointFront="0.0 0.0 30.0" EndPointBack="0.0 30.0 30.0" />
        <Wire Name="8:B3_c3" EndPointFront="4.0 0.0 30.0" EndPointBack="20.0 30.0 30.0" />
        <Wire Name="9:D3_d3" EndPointFront="24.0 0.0 30.0" EndPointBack="24.0 30.0 30.0" />
      </Pattern>
      <Landmarks>
        <Landmark Name="#1" Position="-10.0 -5.0 0.0" />
        <Landmark Name="#2" Position="34.0 -5.0 0.0" />
        <Landmark Name="#3" Position="34.0 35.0 0.0" />
        <Landmark Name="#4" Position="-10.0 35.0 0.0" />
      </Landmarks>
    </Geometry>
  </PhantomDefinition>
</PlusConfiguration>
