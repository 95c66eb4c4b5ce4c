<?xml version="1.0" encoding="utf-8"?>
<TestResults>
 <AlgorithmOptions SegmentationThreshold="10" ImportSegResultsFromFile="" />
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_0">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="0" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="81.7255"
      SegmentationPoints="356.703 235.086 296.992 233.801 178.875 234.023 356.939 329.442 238.098 327.564 178.438 329.091" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.749" Positon="356.939 329.442" />
       <Point id="1" Intensity ="19.8784" Positon="178.875 234.023" />
       <Point id="2" Intensity ="17.1726" Positon="356.703 235.086" />
       <Point id="3" Intensity ="15.5726" Positon="226.174 390.636" />
       <Point id="4" Intensity ="13.8" Positon="178.438 329.091" />
       <Point id="5" Intensity ="12.7804" Positon="305.228 391.26" />
       <Point id="6" Intensity ="6.35294" Positon="238.098 327.564" />
       <Point id="7" Intensity ="2.77255" Positon="296.992 233.801" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_1">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="1" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="79.349"
      SegmentationPoints="356.803 235.178 297.449 233.865 178.87 234.218 356.771 329.322 238.793 327.909 178.523 329.145" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.4353" Positon="356.771 329.322" />
       <Point id="1" Intensity ="18.1137" Positon="178.87 234.218" />
       <Point id="2" Intensity ="17.251" Positon="356.803 235.178" />
       <Point id="3" Intensity ="15.8353" Positon="226.357 390.427" />
       <Point id="4" Intensity ="14.4549" Positon="178.523 329.145" />
       <Point id="5" Intensity ="13.4628" Positon="304.946 390.98" />
       <Point id="6" Intensity ="6.29804" Positon="238.793 327.909" />
       <Point id="7" Intensity ="3.79608" Positon="297.449 233.865" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_2">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="2" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="82.3255"
      SegmentationPoints="356.842 234.981 295.678 233.51 179.542 233.39 356.793 329.177 239.906 327.184 178.357 328.974" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.4235" Positon="356.793 329.177" />
       <Point id="1" Intensity ="18.0784" Positon="356.842 234.981" />
       <Point id="2" Intensity ="16.9294" Positon="179.542 233.39" />
       <Point id="3" Intensity ="15.9333" Positon="226.027 390.726" />
       <Point id="4" Intensity ="14.0471" Positon="178.357 328.974" />
       <Point id="5" Intensity ="11.9333" Positon="304.514 390.243" />
       <Point id="6" Intensity ="7.27844" Positon="295.678 233.51" />
       <Point id="7" Intensity ="6.56863" Positon="239.906 327.184" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_3">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="3" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.2039"
      SegmentationPoints="357.186 235.457 294.334 234.042 179.062 233.989 356.817 329.286 240.915 327.939 178.594 328.877" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.8353" Positon="356.817 329.286" />
       <Point id="1" Intensity ="18.5647" Positon="179.062 233.989" />
       <Point id="2" Intensity ="17.2157" Positon="357.186 235.457" />
       <Point id="3" Intensity ="15.8667" Positon="226.287 390.495" />
       <Point id="4" Intensity ="13.1294" Positon="178.594 328.877" />
       <Point id="5" Intensity ="11.9883" Positon="304.745 390.887" />
       <Point id="6" Intensity ="8.84707" Positon="294.334 234.042" />
       <Point id="7" Intensity ="8.61176" Positon="240.915 327.939" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_4">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="4" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85.9451"
      SegmentationPoints="356.73 234.977 291.675 233.615 179.714 233.319 356.898 329.093 242.973 327.374 178.019 329.033" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.3255" Positon="356.73 234.977" />
       <Point id="1" Intensity ="17.9137" Positon="356.898 329.093" />
       <Point id="2" Intensity ="17.4392" Positon="179.714 233.319" />
       <Point id="3" Intensity ="15.9216" Positon="226.016 390.84" />
       <Point id="4" Intensity ="15.8902" Positon="178.019 329.033" />
       <Point id="5" Intensity ="12.549" Positon="304.781 390.537" />
       <Point id="6" Intensity ="9.87059" Positon="291.675 233.615" />
       <Point id="7" Intensity ="6.50588" Positon="242.973 327.374" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_5">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="5" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.1451"
      SegmentationPoints="356.946 234.87 291.451 233.589 179.664 233.319 356.807 328.893 244.072 327.139 177.994 329.061" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.2706" Positon="356.946 234.87" />
       <Point id="1" Intensity ="17.8274" Positon="356.807 328.893" />
       <Point id="2" Intensity ="17.8" Positon="179.664 233.319" />
       <Point id="3" Intensity ="17.0627" Positon="225.811 390.977" />
       <Point id="4" Intensity ="16.0235" Positon="177.994 329.061" />
       <Point id="5" Intensity ="13.2667" Positon="304.974 390.828" />
       <Point id="6" Intensity ="9.85099" Positon="291.451 233.589" />
       <Point id="7" Intensity ="5.37255" Positon="244.072 327.139" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_6">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="6" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.6196"
      SegmentationPoints="357.166 234.872 290.116 233.474 179.698 233.092 357.091 329.039 245.615 326.877 178.154 328.809" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.502" Positon="357.166 234.872" />
       <Point id="1" Intensity ="18.4196" Positon="179.698 233.092" />
       <Point id="2" Intensity ="17.6314" Positon="357.091 329.039" />
       <Point id="3" Intensity ="16.8157" Positon="226.124 390.693" />
       <Point id="4" Intensity ="15.4588" Positon="178.154 328.809" />
       <Point id="5" Intensity ="11.8275" Positon="304.571 390.228" />
       <Point id="6" Intensity ="10.2627" Positon="290.116 233.474" />
       <Point id="7" Intensity ="6.3451" Positon="245.615 326.877" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_7">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="7" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85.047"
      SegmentationPoints="357.009 234.355 288.47 233.17 179.721 233.031 357.098 328.77 246.824 326.821 178.058 328.797" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.3176" Positon="179.721 233.031" />
       <Point id="1" Intensity ="18.302" Positon="357.009 234.355" />
       <Point id="2" Intensity ="17.7216" Positon="357.098 328.77" />
       <Point id="3" Intensity ="15.9176" Positon="226.272 390.561" />
       <Point id="4" Intensity ="15.0667" Positon="178.058 328.797" />
       <Point id="5" Intensity ="12.6902" Positon="304.758 390.388" />
       <Point id="6" Intensity ="8.72941" Positon="246.824 326.821" />
       <Point id="7" Intensity ="6.90981" Positon="288.47 233.17" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_8">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="8" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="87.0941"
      SegmentationPoints="357.292 234.409 286.882 232.901 180.026 232.753 357.263 328.753 248.376 326.779 177.959 328.766" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.502" Positon="180.026 232.753" />
       <Point id="1" Intensity ="17.7137" Positon="357.263 328.753" />
       <Point id="2" Intensity ="17.1059" Positon="357.292 234.409" />
       <Point id="3" Intensity ="16.2745" Positon="226.154 390.559" />
       <Point id="4" Intensity ="13.8863" Positon="177.959 328.766" />
       <Point id="5" Intensity ="13.3961" Positon="304.921 390.908" />
       <Point id="6" Intensity ="9.97647" Positon="286.882 232.901" />
       <Point id="7" Intensity ="9.90981" Positon="248.376 326.779" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_9">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="9" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.5765"
      SegmentationPoints="357.044 233.926 285.248 232.542 180.597 232.366 357.288 328.341 250.02 326.36 177.896 328.534" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.6" Positon="357.288 328.341" />
       <Point id="1" Intensity ="20.349" Positon="180.597 232.366" />
       <Point id="2" Intensity ="18.8039" Positon="357.044 233.926" />
       <Point id="3" Intensity ="16.5726" Positon="226.109 390.616" />
       <Point id="4" Intensity ="12.5451" Positon="177.896 328.534" />
       <Point id="5" Intensity ="12.4039" Positon="304.947 391.036" />
       <Point id="6" Intensity ="7.21961" Positon="250.02 326.36" />
       <Point id="7" Intensity ="5.05883" Positon="285.248 232.542" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_10">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="10" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="87.1255"
      SegmentationPoints="357.134 233.896 284.366 232.391 180.54 232.111 357.416 328.441 250.925 326.031 178.398 327.798" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.7176" Positon="357.416 328.441" />
       <Point id="1" Intensity ="20.1255" Positon="357.134 233.896" />
       <Point id="2" Intensity ="20.0706" Positon="180.54 232.111" />
       <Point id="3" Intensity ="16.1098" Positon="225.96 390.873" />
       <Point id="4" Intensity ="12.9451" Positon="178.398 327.798" />
       <Point id="5" Intensity ="12.0157" Positon="304.901 390.655" />
       <Point id="6" Intensity ="7.15294" Positon="250.925 326.031" />
       <Point id="7" Intensity ="5.11373" Positon="284.366 232.391" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_11">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="11" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.6784"
      SegmentationPoints="357.065 233.151 283.557 231.646 181.282 231.256 357.697 327.776 251.825 325.712 178.967 327.021" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.1059" Positon="357.697 327.776" />
       <Point id="1" Intensity ="18.9412" Positon="181.282 231.256" />
       <Point id="2" Intensity ="17.7451" Positon="357.065 233.151" />
       <Point id="3" Intensity ="16.4549" Positon="226.119 390.619" />
       <Point id="4" Intensity ="16.0118" Positon="178.967 327.021" />
       <Point id="5" Intensity ="12.8196" Positon="304.891 390.633" />
       <Point id="6" Intensity ="9.23137" Positon="251.825 325.712" />
       <Point id="7" Intensity ="8.64314" Positon="283.557 231.646" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_12">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="12" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.3922"
      SegmentationPoints="357.719 233.261 283.901 231.724 181.158 231.744 357.827 327.75 253.103 325.778 178.79 327.37" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.2667" Positon="357.827 327.75" />
       <Point id="1" Intensity ="20.2667" Positon="357.719 233.261" />
       <Point id="2" Intensity ="19.5726" Positon="181.158 231.744" />
       <Point id="3" Intensity ="15.1255" Positon="226.3 390.659" />
       <Point id="4" Intensity ="13.3059" Positon="178.79 327.37" />
       <Point id="5" Intensity ="12.8706" Positon="305.134 391.267" />
       <Point id="6" Intensity ="7.44706" Positon="283.901 231.724" />
       <Point id="7" Intensity ="6.53334" Positon="253.103 325.778" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_13">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="13" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.4"
      SegmentationPoints="357.608 233.686 283.843 232.264 180.636 231.402 357.531 328.037 254.379 325.766 179.175 326.677" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.8784" Positon="357.608 233.686" />
       <Point id="1" Intensity ="19.5725" Positon="357.531 328.037" />
       <Point id="2" Intensity ="18.651" Positon="180.636 231.402" />
       <Point id="3" Intensity ="15.8392" Positon="226.157 390.655" />
       <Point id="4" Intensity ="14.9608" Positon="179.175 326.677" />
       <Point id="5" Intensity ="12.5726" Positon="304.899 390.968" />
       <Point id="6" Intensity ="7.40392" Positon="254.379 325.766" />
       <Point id="7" Intensity ="6.93333" Positon="283.843 232.264" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_14">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="14" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="82.6745"
      SegmentationPoints="357.278 233.103 279.788 231.058 180.146 231.202 357.277 327.432 256.74 325.831 178.595 326.499" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.1098" Positon="357.277 327.432" />
       <Point id="1" Intensity ="20.0353" Positon="357.278 233.103" />
       <Point id="2" Intensity ="15.8471" Positon="226.07 390.739" />
       <Point id="3" Intensity ="15.4628" Positon="180.146 231.202" />
       <Point id="4" Intensity ="14.2157" Positon="178.595 326.499" />
       <Point id="5" Intensity ="13.8118" Positon="304.774 390.758" />
       <Point id="6" Intensity ="9.07059" Positon="256.74 325.831" />
       <Point id="7" Intensity ="3.78039" Positon="279.788 231.058" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_15">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="15" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="94.6196"
      SegmentationPoints="357.339 232.728 278.846 231.111 179.881 230.927 357.271 327.131 257.424 324.799 179.191 325.548" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.7294" Positon="357.271 327.131" />
       <Point id="1" Intensity ="21.2078" Positon="357.339 232.728" />
       <Point id="2" Intensity ="18.2039" Positon="179.881 230.927" />
       <Point id="3" Intensity ="16.6" Positon="179.191 325.548" />
       <Point id="4" Intensity ="15.7569" Positon="226.056 390.683" />
       <Point id="5" Intensity ="11.698" Positon="304.85 390.565" />
       <Point id="6" Intensity ="10.2235" Positon="278.846 231.111" />
       <Point id="7" Intensity ="5.65491" Positon="257.424 324.799" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_16">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="16" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="94.1804"
      SegmentationPoints="357.158 232.526 277.474 231.041 180.045 231.094 357.18 327.2 258.204 325 178.917 325.973" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.9647" Positon="357.18 327.2" />
       <Point id="1" Intensity ="20.5882" Positon="357.158 232.526" />
       <Point id="2" Intensity ="19.9922" Positon="180.045 231.094" />
       <Point id="3" Intensity ="15.8353" Positon="178.917 325.973" />
       <Point id="4" Intensity ="15.4392" Positon="226.22 390.566" />
       <Point id="5" Intensity ="12.5608" Positon="304.437 390.204" />
       <Point id="6" Intensity ="10.6941" Positon="277.474 231.041" />
       <Point id="7" Intensity ="5.10588" Positon="258.204 325" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_17">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="17" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.6392"
      SegmentationPoints="356.896 232.052 276.822 231 179.837 230.878 357.21 326.689 259.58 324.819 179.017 325.672" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.0667" Positon="357.21 326.689" />
       <Point id="1" Intensity ="19.5059" Positon="356.896 232.052" />
       <Point id="2" Intensity ="17.4235" Positon="179.837 230.878" />
       <Point id="3" Intensity ="17.0549" Positon="179.017 325.672" />
       <Point id="4" Intensity ="15.2392" Positon="226.099 390.68" />
       <Point id="5" Intensity ="13.7882" Positon="304.961 391.123" />
       <Point id="6" Intensity ="7.89412" Positon="259.58 324.819" />
       <Point id="7" Intensity ="6.69412" Positon="276.822 231" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_18">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="18" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.549"
      SegmentationPoints="357.468 232.395 276.089 231 180.494 230.71 357.558 326.863 260.744 324.896 179.273 325.436" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.3647" Positon="357.468 232.395" />
       <Point id="1" Intensity ="18.8588" Positon="357.558 326.863" />
       <Point id="2" Intensity ="18.6471" Positon="180.494 230.71" />
       <Point id="3" Intensity ="16.8118" Positon="179.273 325.436" />
       <Point id="4" Intensity ="15.9412" Positon="226.125 390.657" />
       <Point id="5" Intensity ="12.9333" Positon="304.848 390.724" />
       <Point id="6" Intensity ="11.2941" Positon="276.089 231" />
       <Point id="7" Intensity ="5.57255" Positon="260.744 324.896" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_19">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="19" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.4667"
      SegmentationPoints="357.009 231.803 274.273 231 180.39 230.396 357.671 326.533 262.391 324.867 178.768 325.362" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.6079" Positon="357.671 326.533" />
       <Point id="1" Intensity ="19.8196" Positon="357.009 231.803" />
       <Point id="2" Intensity ="17.2706" Positon="180.39 230.396" />
       <Point id="3" Intensity ="16.0784" Positon="226.091 390.807" />
       <Point id="4" Intensity ="13.549" Positon="304.822 390.849" />
       <Point id="5" Intensity ="13.3608" Positon="178.768 325.362" />
       <Point id="6" Intensity ="9.91765" Positon="274.273 231" />
       <Point id="7" Intensity ="7.4902" Positon="262.391 324.867" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_20">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="20" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.8039"
      SegmentationPoints="357.687 231.924 272 230 180.202 230.203 357.679 326.49 265.424 324.79 178.536 325.018" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.3843" Positon="357.687 231.924" />
       <Point id="1" Intensity ="20.9294" Positon="357.679 326.49" />
       <Point id="2" Intensity ="19.7726" Positon="180.202 230.203" />
       <Point id="3" Intensity ="15.6824" Positon="178.536 325.018" />
       <Point id="4" Intensity ="14.7372" Positon="226.101 390.698" />
       <Point id="5" Intensity ="13.502" Positon="304.781 390.759" />
       <Point id="6" Intensity ="6.3451" Positon="265.424 324.79" />
       <Point id="7" Intensity ="1.6902" Positon="272 230" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_21">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="21" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.7608"
      SegmentationPoints="357.727 231.616 273.245 230 180.509 229.878 357.686 326.242 266.775 324 178.586 324.943" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.5137" Positon="357.727 231.616" />
       <Point id="1" Intensity ="21.7647" Positon="357.686 326.242" />
       <Point id="2" Intensity ="20.9765" Positon="180.509 229.878" />
       <Point id="3" Intensity ="16.5765" Positon="226.264 390.599" />
       <Point id="4" Intensity ="15.7569" Positon="178.586 324.943" />
       <Point id="5" Intensity ="12.3883" Positon="304.71 390.308" />
       <Point id="6" Intensity ="4.99216" Positon="266.775 324" />
       <Point id="7" Intensity ="4.75686" Positon="273.245 230" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_22">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="22" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.549"
      SegmentationPoints="358.277 231.093 270.675 230 181.182 229.463 357.898 325.768 268.227 323.867 178.621 324.66" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.0745" Positon="358.277 231.093" />
       <Point id="1" Intensity ="20.3765" Positon="357.898 325.768" />
       <Point id="2" Intensity ="19.4706" Positon="181.182 229.463" />
       <Point id="3" Intensity ="15.6157" Positon="178.621 324.66" />
       <Point id="4" Intensity ="15.1569" Positon="226.206 390.622" />
       <Point id="5" Intensity ="12.1177" Positon="304.764 390.734" />
       <Point id="6" Intensity ="6.52549" Positon="268.227 323.867" />
       <Point id="7" Intensity ="5.48628" Positon="270.675 230" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_23">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="23" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.2471"
      SegmentationPoints="357.902 230.896 269.292 229.624 180.83 228.878 357.659 325.704 269.165 323.183 178.532 323.843" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="25.0784" Positon="180.83 228.878" />
       <Point id="1" Intensity ="22.1529" Positon="357.902 230.896" />
       <Point id="2" Intensity ="18.7294" Positon="357.659 325.704" />
       <Point id="3" Intensity ="15.3804" Positon="226.477 390.259" />
       <Point id="4" Intensity ="14.9647" Positon="178.532 323.843" />
       <Point id="5" Intensity ="13.1412" Positon="304.727 390.764" />
       <Point id="6" Intensity ="4.8902" Positon="269.165 323.183" />
       <Point id="7" Intensity ="2.43137" Positon="269.292 229.624" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_24">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="24" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="94.1177"
      SegmentationPoints="357.977 230.774 264.991 229 180.672 228.714 357.502 325.306 271.25 322.943 178.657 323.436" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.9098" Positon="357.977 230.774" />
       <Point id="1" Intensity ="22.7686" Positon="180.672 228.714" />
       <Point id="2" Intensity ="20.2863" Positon="357.502 325.306" />
       <Point id="3" Intensity ="16.0784" Positon="226.338 390.509" />
       <Point id="4" Intensity ="15.8" Positon="178.657 323.436" />
       <Point id="5" Intensity ="12.8667" Positon="304.715 390.425" />
       <Point id="6" Intensity ="6.45098" Positon="271.25 322.943" />
       <Point id="7" Intensity ="5.90196" Positon="264.991 229" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_25">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="25" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="100.506"
      SegmentationPoints="357.937 230.395 265.13 229 180.56 228.659 357.383 324.623 271.793 322.83 178.315 323.63" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.1255" Positon="357.937 230.395" />
       <Point id="1" Intensity ="21.8824" Positon="180.56 228.659" />
       <Point id="2" Intensity ="20.3922" Positon="357.383 324.623" />
       <Point id="3" Intensity ="18.2235" Positon="178.315 323.63" />
       <Point id="4" Intensity ="16.8549" Positon="225.97 390.811" />
       <Point id="5" Intensity ="13.8196" Positon="305.014 390.969" />
       <Point id="6" Intensity ="9.2902" Positon="265.13 229" />
       <Point id="7" Intensity ="8.59216" Positon="271.793 322.83" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_26">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="26" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="94.4745"
      SegmentationPoints="357.506 230.227 263.99 228.975 179.624 228.609 356.977 324.698 273.187 322.583 177.888 323.494" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="24.4941" Positon="357.506 230.227" />
       <Point id="1" Intensity ="19.6471" Positon="179.624 228.609" />
       <Point id="2" Intensity ="18.6353" Positon="356.977 324.698" />
       <Point id="3" Intensity ="15.7059" Positon="226.164 390.651" />
       <Point id="4" Intensity ="14.5726" Positon="177.888 323.494" />
       <Point id="5" Intensity ="12.3647" Positon="304.853 390.584" />
       <Point id="6" Intensity ="12.2392" Positon="263.99 228.975" />
       <Point id="7" Intensity ="4.88627" Positon="273.187 322.583" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_27">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="27" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="96.1882"
      SegmentationPoints="357.515 230.241 263.092 229 179.521 228.537 356.77 324.345 273.833 322.108 177.675 323.208" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="24.5412" Positon="357.515 230.241" />
       <Point id="1" Intensity ="21.5804" Positon="179.521 228.537" />
       <Point id="2" Intensity ="17.6863" Positon="177.675 323.208" />
       <Point id="3" Intensity ="17.1804" Positon="356.77 324.345" />
       <Point id="4" Intensity ="15.749" Positon="226.089 390.672" />
       <Point id="5" Intensity ="13.1765" Positon="304.732 390.517" />
       <Point id="6" Intensity ="10.651" Positon="263.092 229" />
       <Point id="7" Intensity ="4.54902" Positon="273.833 322.108" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_28">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="28" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="100.094"
      SegmentationPoints="357.114 229.646 261.98 228 179.866 227.69 356.273 323.763 274.415 321.716 177.287 322.817" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="26.0353" Positon="357.114 229.646" />
       <Point id="1" Intensity ="20.1177" Positon="356.273 323.763" />
       <Point id="2" Intensity ="19.3137" Positon="179.866 227.69" />
       <Point id="3" Intensity ="15.1686" Positon="177.287 322.817" />
       <Point id="4" Intensity ="15.0941" Positon="226.146 390.663" />
       <Point id="5" Intensity ="13.1686" Positon="304.545 390.394" />
       <Point id="6" Intensity ="10.2706" Positon="274.415 321.716" />
       <Point id="7" Intensity ="9.18823" Positon="261.98 228" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_29">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="29" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="99.2"
      SegmentationPoints="356.204 228.401 259.468 226.597 177.426 227.032 355.07 322.288 274.232 320.021 176.478 321.148" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="24.7216" Positon="356.204 228.401" />
       <Point id="1" Intensity ="23.5882" Positon="355.07 322.288" />
       <Point id="2" Intensity ="19.2902" Positon="177.426 227.032" />
       <Point id="3" Intensity ="18.2314" Positon="176.478 321.148" />
       <Point id="4" Intensity ="15.6902" Positon="225.95 390.814" />
       <Point id="5" Intensity ="12.2863" Positon="304.644 390.345" />
       <Point id="6" Intensity ="6.88235" Positon="274.232 320.021" />
       <Point id="7" Intensity ="6.48628" Positon="259.468 226.597" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_30">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="30" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="106.875"
      SegmentationPoints="356.206 227.979 256.27 226 177.118 226.494 354.85 321.823 275.957 319.97 175.548 321.15" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="24.7412" Positon="356.206 227.979" />
       <Point id="1" Intensity ="21.2235" Positon="354.85 321.823" />
       <Point id="2" Intensity ="21.0392" Positon="175.548 321.15" />
       <Point id="3" Intensity ="17.3216" Positon="177.118 226.494" />
       <Point id="4" Intensity ="15.6392" Positon="226.198 390.664" />
       <Point id="5" Intensity ="13.2314" Positon="304.964 390.983" />
       <Point id="6" Intensity ="11.7412" Positon="256.27 226" />
       <Point id="7" Intensity ="10.8078" Positon="275.957 319.97" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_31">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="31" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="101.729"
      SegmentationPoints="356.043 227.647 254.308 225 176.002 225.943 354.381 321.428 278.334 319.502 174.379 320.655" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="24.502" Positon="356.043 227.647" />
       <Point id="1" Intensity ="23.0118" Positon="176.002 225.943" />
       <Point id="2" Intensity ="19.4" Positon="354.381 321.428" />
       <Point id="3" Intensity ="16.7216" Positon="174.379 320.655" />
       <Point id="4" Intensity ="16.2" Positon="226.142 390.756" />
       <Point id="5" Intensity ="13.8039" Positon="304.816 390.777" />
       <Point id="6" Intensity ="9.73333" Positon="278.334 319.502" />
       <Point id="7" Intensity ="8.36078" Positon="254.308 225" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_32">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="32" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.1294"
      SegmentationPoints="354.23 226.917 251.346 225 176.212 225.595 353.325 321.074 278.187 319.186 174.002 320.933" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.4824" Positon="354.23 226.917" />
       <Point id="1" Intensity ="21.3686" Positon="353.325 321.074" />
       <Point id="2" Intensity ="19.9451" Positon="176.212 225.595" />
       <Point id="3" Intensity ="15.7216" Positon="226.036 390.746" />
       <Point id="4" Intensity ="13.349" Positon="174.002 320.933" />
       <Point id="5" Intensity ="12.8432" Positon="304.66 390.388" />
       <Point id="6" Intensity ="8.61961" Positon="278.187 319.186" />
       <Point id="7" Intensity ="6.36471" Positon="251.346 225" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_33">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="33" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="96.0941"
      SegmentationPoints="354.12 226.799 250.35 225.077 175.915 225.845 353.505 320.972 278.885 319.108 174.699 320.096" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.0431" Positon="353.505 320.972" />
       <Point id="1" Intensity ="22.9098" Positon="175.915 225.845" />
       <Point id="2" Intensity ="22.0275" Positon="354.12 226.799" />
       <Point id="3" Intensity ="15.851" Positon="226.081 390.702" />
       <Point id="4" Intensity ="13.7255" Positon="174.699 320.096" />
       <Point id="5" Intensity ="11.9216" Positon="304.48 390.35" />
       <Point id="6" Intensity ="7.88628" Positon="278.885 319.108" />
       <Point id="7" Intensity ="6.50196" Positon="250.35 225.077" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_34">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="34" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.4392"
      SegmentationPoints="353.674 226.408 245.689 225.482 175.497 226.182 353.368 320.841 280.63 319.249 174.204 320.428" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.2353" Positon="353.368 320.841" />
       <Point id="1" Intensity ="21.702" Positon="353.674 226.408" />
       <Point id="2" Intensity ="21.2471" Positon="175.497 226.182" />
       <Point id="3" Intensity ="16.1059" Positon="225.948 390.851" />
       <Point id="4" Intensity ="13.3765" Positon="174.204 320.428" />
       <Point id="5" Intensity ="12.4196" Positon="305.105 391.127" />
       <Point id="6" Intensity ="9.30588" Positon="280.63 319.249" />
       <Point id="7" Intensity ="2.57255" Positon="245.689 225.482" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_35">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="35" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.1686"
      SegmentationPoints="353.432 226.137 247.742 224.392 175.577 225.851 353.478 320.682 281.425 318.69 174.327 319.906" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.9137" Positon="353.432 226.137" />
       <Point id="1" Intensity ="20.5451" Positon="353.478 320.682" />
       <Point id="2" Intensity ="19.6628" Positon="175.577 225.851" />
       <Point id="3" Intensity ="15.1412" Positon="226.191 390.54" />
       <Point id="4" Intensity ="14.8157" Positon="174.327 319.906" />
       <Point id="5" Intensity ="12.9137" Positon="304.974 390.903" />
       <Point id="6" Intensity ="9.95294" Positon="281.425 318.69" />
       <Point id="7" Intensity ="5.27843" Positon="247.742 224.392" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_36">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="36" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.9373"
      SegmentationPoints="353.016 225.898 246.169 224.506 175.63 225.346 353.361 320.543 282.7 318.67 174.424 319.365" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.9333" Positon="353.016 225.898" />
       <Point id="1" Intensity ="20.0824" Positon="353.361 320.543" />
       <Point id="2" Intensity ="16.8" Positon="175.63 225.346" />
       <Point id="3" Intensity ="16.1569" Positon="226.107 390.662" />
       <Point id="4" Intensity ="15.7608" Positon="174.424 319.365" />
       <Point id="5" Intensity ="13.4784" Positon="304.571 390.43" />
       <Point id="6" Intensity ="9.57255" Positon="246.169 224.506" />
       <Point id="7" Intensity ="8.78824" Positon="282.7 318.67" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_37">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="37" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="94.9373"
      SegmentationPoints="353.074 225.302 245.172 223.78 175.599 224.814 353.407 320.085 283.939 318.163 173.841 319.028" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.1294" Positon="353.407 320.085" />
       <Point id="1" Intensity ="20.7098" Positon="353.074 225.302" />
       <Point id="2" Intensity ="18.2784" Positon="175.599 224.814" />
       <Point id="3" Intensity ="16.8823" Positon="173.841 319.028" />
       <Point id="4" Intensity ="16.0863" Positon="226.102 390.738" />
       <Point id="5" Intensity ="12.3373" Positon="304.391 390.203" />
       <Point id="6" Intensity ="10.8314" Positon="283.939 318.163" />
       <Point id="7" Intensity ="7.10588" Positon="245.172 223.78" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_38">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="38" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.1883"
      SegmentationPoints="352.522 225.186 244.058 223.881 175.476 224.901 353.222 320.19 284.683 318.352 173.689 319.157" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.0157" Positon="352.522 225.186" />
       <Point id="1" Intensity ="19.3765" Positon="353.222 320.19" />
       <Point id="2" Intensity ="18.1412" Positon="175.476 224.901" />
       <Point id="3" Intensity ="16.502" Positon="173.689 319.157" />
       <Point id="4" Intensity ="16.2784" Positon="226.066 390.648" />
       <Point id="5" Intensity ="12.2235" Positon="304.485 390.223" />
       <Point id="6" Intensity ="9.91373" Positon="284.683 318.352" />
       <Point id="7" Intensity ="6.23922" Positon="244.058 223.881" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_39">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="39" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.9137"
      SegmentationPoints="351.975 224.793 243.726 223.748 175.529 224.731 353.118 319.892 285.518 317.904 173.482 319.146" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.7961" Positon="353.118 319.892" />
       <Point id="1" Intensity ="20.5451" Positon="351.975 224.793" />
       <Point id="2" Intensity ="16.5137" Positon="225.858 390.99" />
       <Point id="3" Intensity ="15.7451" Positon="173.482 319.146" />
       <Point id="4" Intensity ="15.4078" Positon="175.529 224.731" />
       <Point id="5" Intensity ="13.3843" Positon="304.952 390.949" />
       <Point id="6" Intensity ="9.75686" Positon="285.518 317.904" />
       <Point id="7" Intensity ="6.66275" Positon="243.726 223.748" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_40">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="40" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="92.1843"
      SegmentationPoints="351.846 224.696 243.351 223.616 175.509 224.341 353.074 319.81 286.466 318.056 173.154 319.04" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.1294" Positon="351.846 224.696" />
       <Point id="1" Intensity ="20.4392" Positon="353.074 319.81" />
       <Point id="2" Intensity ="17.7137" Positon="173.154 319.04" />
       <Point id="3" Intensity ="17.0628" Positon="225.965 390.848" />
       <Point id="4" Intensity ="16.8981" Positon="175.509 224.341" />
       <Point id="5" Intensity ="12.4706" Positon="304.792 390.691" />
       <Point id="6" Intensity ="10.349" Positon="286.466 318.056" />
       <Point id="7" Intensity ="5.6549" Positon="243.351 223.616" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_41">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="41" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.5608"
      SegmentationPoints="351.474 224.554 240.961 223.631 175.247 224.426 352.841 319.706 287.528 317.976 173.128 318.919" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.3451" Positon="351.474 224.554" />
       <Point id="1" Intensity ="19.4157" Positon="352.841 319.706" />
       <Point id="2" Intensity ="16.3294" Positon="173.128 318.919" />
       <Point id="3" Intensity ="16.3137" Positon="175.247 224.426" />
       <Point id="4" Intensity ="16.2079" Positon="226.065 390.769" />
       <Point id="5" Intensity ="11.8941" Positon="304.613 390.289" />
       <Point id="6" Intensity ="11.2549" Positon="287.528 317.976" />
       <Point id="7" Intensity ="5.90196" Positon="240.961 223.631" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_42">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="42" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.4549"
      SegmentationPoints="351.436 224.368 239.15 223.649 175.496 224.024 352.683 319.423 288.374 317.653 173.106 318.672" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.3216" Positon="351.436 224.368" />
       <Point id="1" Intensity ="19.0706" Positon="352.683 319.423" />
       <Point id="2" Intensity ="16.2235" Positon="175.496 224.024" />
       <Point id="3" Intensity ="15.7961" Positon="173.106 318.672" />
       <Point id="4" Intensity ="15.6588" Positon="226.202 390.656" />
       <Point id="5" Intensity ="12.2667" Positon="304.884 390.694" />
       <Point id="6" Intensity ="10.1569" Positon="288.374 317.653" />
       <Point id="7" Intensity ="7.88628" Positon="239.15 223.649" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_43">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="43" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="99.9726"
      SegmentationPoints="351.33 224.146 237.91 223.396 174.796 223.987 352.165 319.031 289.248 317.428 172.527 318.5" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.9294" Positon="351.33 224.146" />
       <Point id="1" Intensity ="20.8157" Positon="174.796 223.987" />
       <Point id="2" Intensity ="18.8627" Positon="172.527 318.5" />
       <Point id="3" Intensity ="18.7294" Positon="352.165 319.031" />
       <Point id="4" Intensity ="16.5137" Positon="226.035 390.601" />
       <Point id="5" Intensity ="14.3569" Positon="304.722 390.88" />
       <Point id="6" Intensity ="12.1647" Positon="289.248 317.428" />
       <Point id="7" Intensity ="6.47059" Positon="237.91 223.396" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_44">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="44" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.9255"
      SegmentationPoints="350.851 224.045 237.86 223.717 174.879 224.226 352.022 318.867 289.896 317.305 172.346 318.859" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.5451" Positon="350.851 224.045" />
       <Point id="1" Intensity ="18.1372" Positon="352.022 318.867" />
       <Point id="2" Intensity ="16.2588" Positon="226.246 390.638" />
       <Point id="3" Intensity ="15.4275" Positon="174.879 224.226" />
       <Point id="4" Intensity ="15.1059" Positon="172.346 318.859" />
       <Point id="5" Intensity ="14.4941" Positon="304.818 390.911" />
       <Point id="6" Intensity ="9.44706" Positon="237.86 223.717" />
       <Point id="7" Intensity ="8.26274" Positon="289.896 317.305" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_45">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="45" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.6823"
      SegmentationPoints="350.758 224.162 235.23 223.312 174.098 224.162 351.468 318.956 292.423 317.475 171.618 318.909" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.8627" Positon="350.758 224.162" />
       <Point id="1" Intensity ="18.4" Positon="174.098 224.162" />
       <Point id="2" Intensity ="18.1451" Positon="351.468 318.956" />
       <Point id="3" Intensity ="16.5843" Positon="171.618 318.909" />
       <Point id="4" Intensity ="15.6314" Positon="226.104 390.716" />
       <Point id="5" Intensity ="13.5882" Positon="304.754 390.892" />
       <Point id="6" Intensity ="9.9451" Positon="292.423 317.475" />
       <Point id="7" Intensity ="6.7451" Positon="235.23 223.312" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_46">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="46" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.6863"
      SegmentationPoints="350.526 223.386 230.637 223.372 174.544 223.481 350.856 317.616 293.187 316.654 171.317 318.831" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.4078" Positon="350.526 223.386" />
       <Point id="1" Intensity ="17.0039" Positon="350.856 317.616" />
       <Point id="2" Intensity ="16.6824" Positon="226.063 390.686" />
       <Point id="3" Intensity ="15.7529" Positon="171.317 318.831" />
       <Point id="4" Intensity ="14.4471" Positon="174.544 223.481" />
       <Point id="5" Intensity ="12.9333" Positon="293.187 316.654" />
       <Point id="6" Intensity ="12.2706" Positon="304.859 390.62" />
       <Point id="7" Intensity ="4.14118" Positon="230.637 223.372" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_47">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="47" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.8314"
      SegmentationPoints="350.402 223.959 230.427 223.504 173.792 223.977 351.18 318.325 293.122 317.066 171.15 318.823" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.5176" Positon="350.402 223.959" />
       <Point id="1" Intensity ="19.0667" Positon="173.792 223.977" />
       <Point id="2" Intensity ="17.698" Positon="171.15 318.823" />
       <Point id="3" Intensity ="16.9961" Positon="226.146 390.649" />
       <Point id="4" Intensity ="16.5098" Positon="351.18 318.325" />
       <Point id="5" Intensity ="13.0275" Positon="304.348 390.241" />
       <Point id="6" Intensity ="10.5529" Positon="293.122 317.066" />
       <Point id="7" Intensity ="4.48627" Positon="230.427 223.504" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_48">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="48" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="93.3843"
      SegmentationPoints="350.072 223.584 229.492 223.184 173.655 223.717 350.747 317.938 294.341 316.818 171.397 318.247" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.0235" Positon="350.072 223.584" />
       <Point id="1" Intensity ="18.3921" Positon="173.655 223.717" />
       <Point id="2" Intensity ="16.3451" Positon="350.747 317.938" />
       <Point id="3" Intensity ="15.8824" Positon="171.397 318.247" />
       <Point id="4" Intensity ="15.8784" Positon="226.251 390.595" />
       <Point id="5" Intensity ="13.4353" Positon="304.571 390.652" />
       <Point id="6" Intensity ="13.4118" Positon="294.341 316.818" />
       <Point id="7" Intensity ="7.32941" Positon="229.492 223.184" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_49">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="49" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="80.6353"
      SegmentationPoints="349.075 222.595 229.642 222.662 173.003 223.718 350.379 317.265 294.894 316.233 170.711 318.276" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.8118" Positon="173.003 223.718" />
       <Point id="1" Intensity ="16.1725" Positon="170.711 318.276" />
       <Point id="2" Intensity ="15.7647" Positon="225.853 390.934" />
       <Point id="3" Intensity ="15.5843" Positon="349.075 222.595" />
       <Point id="4" Intensity ="15.1569" Positon="350.379 317.265" />
       <Point id="5" Intensity ="13.3216" Positon="304.86 390.843" />
       <Point id="6" Intensity ="8.52942" Positon="294.894 316.233" />
       <Point id="7" Intensity ="6.38039" Positon="229.642 222.662" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_50">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="50" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.5883"
      SegmentationPoints="348.735 222.367 228.781 222.298 173.516 222.754 349.776 316.67 296.235 316.076 170.583 317.568" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.8314" Positon="348.735 222.367" />
       <Point id="1" Intensity ="16.4" Positon="349.776 316.67" />
       <Point id="2" Intensity ="16.0078" Positon="173.516 222.754" />
       <Point id="3" Intensity ="15.8784" Positon="226.071 390.651" />
       <Point id="4" Intensity ="13.8824" Positon="170.583 317.568" />
       <Point id="5" Intensity ="13.3098" Positon="304.874 390.807" />
       <Point id="6" Intensity ="9.49804" Positon="296.235 316.076" />
       <Point id="7" Intensity ="8.96863" Positon="228.781 222.298" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_51">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="51" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="83.2824"
      SegmentationPoints="348.568 222.198 227.685 221.714 173.672 222.265 349.645 316.464 297.489 316.024 170.935 316.709" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.7882" Positon="348.568 222.198" />
       <Point id="1" Intensity ="16.702" Positon="349.645 316.464" />
       <Point id="2" Intensity ="16.1255" Positon="225.943 390.851" />
       <Point id="3" Intensity ="15.9412" Positon="173.672 222.265" />
       <Point id="4" Intensity ="13.7922" Positon="304.936 390.893" />
       <Point id="5" Intensity ="10.9804" Positon="170.935 316.709" />
       <Point id="6" Intensity ="10.9647" Positon="297.489 316.024" />
       <Point id="7" Intensity ="6.90588" Positon="227.685 221.714" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_52">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="52" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="78.1059"
      SegmentationPoints="348.61 221.492 226.544 221.593 173.661 222.102 349.551 316.004 297.939 315.224 170.33 317.074" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="17.9294" Positon="348.61 221.492" />
       <Point id="1" Intensity ="17.149" Positon="225.919 390.904" />
       <Point id="2" Intensity ="16.6667" Positon="173.661 222.102" />
       <Point id="3" Intensity ="16.6314" Positon="349.551 316.004" />
       <Point id="4" Intensity ="12.8275" Positon="304.771 390.707" />
       <Point id="5" Intensity ="12.0784" Positon="170.33 317.074" />
       <Point id="6" Intensity ="9.1451" Positon="297.939 315.224" />
       <Point id="7" Intensity ="5.6549" Positon="226.544 221.593" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_53">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="53" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.4549"
      SegmentationPoints="348.798 222.342 225.37 222.051 174.122 222.426 350.034 316.801 299.976 316.063 170.827 317.281" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.1804" Positon="348.798 222.342" />
       <Point id="1" Intensity ="17.0471" Positon="350.034 316.801" />
       <Point id="2" Intensity ="16.5451" Positon="225.941 390.794" />
       <Point id="3" Intensity ="15.6902" Positon="174.122 222.426" />
       <Point id="4" Intensity ="14.7882" Positon="170.827 317.281" />
       <Point id="5" Intensity ="13.1177" Positon="304.947 390.812" />
       <Point id="6" Intensity ="8.67059" Positon="299.976 316.063" />
       <Point id="7" Intensity ="7.07843" Positon="225.37 222.051" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_54">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="54" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85.9255"
      SegmentationPoints="348.493 222.031 224.995 221.394 173.629 222.139 349.675 316.402 300.871 315.845 170.402 317.077" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.498" Positon="348.493 222.031" />
       <Point id="1" Intensity ="17.8784" Positon="349.675 316.402" />
       <Point id="2" Intensity ="16.6079" Positon="173.629 222.139" />
       <Point id="3" Intensity ="16.4628" Positon="225.949 390.781" />
       <Point id="4" Intensity ="13.851" Positon="170.402 317.077" />
       <Point id="5" Intensity ="12.0275" Positon="304.591 390.369" />
       <Point id="6" Intensity ="10.6588" Positon="300.871 315.845" />
       <Point id="7" Intensity ="4.43137" Positon="224.995 221.394" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_55">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="55" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="83.0902"
      SegmentationPoints="349.846 222.683 222.975 221.753 174.664 222.243 350.648 317.205 302.769 316.137 171.175 316.997" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.3647" Positon="349.846 222.683" />
       <Point id="1" Intensity ="17.8196" Positon="350.648 317.205" />
       <Point id="2" Intensity ="15.3882" Positon="226.163 390.528" />
       <Point id="3" Intensity ="15.0549" Positon="171.175 316.997" />
       <Point id="4" Intensity ="14.498" Positon="174.664 222.243" />
       <Point id="5" Intensity ="13.1569" Positon="304.982 390.843" />
       <Point id="6" Intensity ="8.92941" Positon="302.769 316.137" />
       <Point id="7" Intensity ="6.42353" Positon="222.975 221.753" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_56">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="56" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="73.1843"
      SegmentationPoints="350.155 222.763 223.745 221.669 174.723 221.79 350.225 316.893 303.742 316.047 171.925 315.818" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="16.6471" Positon="226.057 390.849" />
       <Point id="1" Intensity ="15.5765" Positon="350.155 222.763" />
       <Point id="2" Intensity ="15.2745" Positon="350.225 316.893" />
       <Point id="3" Intensity ="14.698" Positon="174.723 221.79" />
       <Point id="4" Intensity ="13.5373" Positon="304.551 390.452" />
       <Point id="5" Intensity ="11.7294" Positon="171.925 315.818" />
       <Point id="6" Intensity ="9.61961" Positon="303.742 316.047" />
       <Point id="7" Intensity ="6.28628" Positon="223.745 221.669" />
       <Point id="8" Intensity ="4.63922" Positon="264.84 337.448" />
       <Point id="9" Intensity ="0.682353" Positon="230 337" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_57">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="57" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="25.5686"
      SegmentationPoints="349.011 222.291 222.551 221.965 176.16 221.92 350.526 317.472 304.14 316.539 172.266 316.67" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="16.8196" Positon="226.149 390.614" />
       <Point id="1" Intensity ="13.3098" Positon="304.791 390.707" />
       <Point id="2" Intensity ="7.36471" Positon="304.14 316.539" />
       <Point id="3" Intensity ="6.16471" Positon="350.526 317.472" />
       <Point id="4" Intensity ="6.14902" Positon="222.551 221.965" />
       <Point id="5" Intensity ="4.54903" Positon="401.109 338.952" />
       <Point id="6" Intensity ="3.44706" Positon="172.266 316.67" />
       <Point id="7" Intensity ="2.31373" Positon="259.571 335.364" />
       <Point id="8" Intensity ="2.25882" Positon="379.627 334.896" />
       <Point id="9" Intensity ="2" Positon="185.91 338.99" />
       <Point id="10" Intensity ="1.94118" Positon="336.929 338.133" />
       <Point id="11" Intensity ="1.63529" Positon="171.379 341.369" />
       <Point id="12" Intensity ="1.41569" Positon="349.011 222.291" />
       <Point id="13" Intensity ="1.25882" Positon="298.349 336.477" />
       <Point id="14" Intensity ="1.15294" Positon="226.473 325.296" />
       <Point id="15" Intensity ="1.02745" Positon="176.16 221.92" />
       <Point id="16" Intensity ="0.976471" Positon="174.157 331.438" />
       <Point id="17" Intensity ="0.909804" Positon="218 337" />
       <Point id="18" Intensity ="0.909804" Positon="374 340" />
       <Point id="19" Intensity ="0.886275" Positon="230.212 338.947" />
       <Point id="20" Intensity ="0.878431" Positon="144.339 339.429" />
       <Point id="21" Intensity ="0.87451" Positon="123.215 335.408" />
       <Point id="22" Intensity ="0.67451" Positon="208.331 336.332" />
       <Point id="23" Intensity ="0.576471" Positon="274.837 321.367" />
       <Point id="24" Intensity ="0.482353" Positon="129.341 342.341" />
       <Point id="25" Intensity ="0.423529" Positon="288 340.5" />
       <Point id="26" Intensity ="0.341176" Positon="258 318" />
       <Point id="27" Intensity ="0.341176" Positon="267 375" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_58">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="58" />
    <Output SegmentationSuccess="0" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="16.0157" Positon="226.019 390.801" />
       <Point id="1" Intensity ="12.7804" Positon="304.787 390.765" />
       <Point id="2" Intensity ="6.32942" Positon="262.295 293.191" />
       <Point id="3" Intensity ="5.07844" Positon="259.397 330.311" />
       <Point id="4" Intensity ="3.41569" Positon="283.079 328.489" />
       <Point id="5" Intensity ="3.31765" Positon="167.362 340.706" />
       <Point id="6" Intensity ="3.09804" Positon="92.4303 336.297" />
       <Point id="7" Intensity ="2.63922" Positon="184.869 338.988" />
       <Point id="8" Intensity ="2.51373" Positon="123.821 337.809" />
       <Point id="9" Intensity ="2.32157" Positon="168.569 317.336" />
       <Point id="10" Intensity ="1.93726" Positon="172.737 330.844" />
       <Point id="11" Intensity ="1.67059" Positon="222.859 325.937" />
       <Point id="12" Intensity ="1.60784" Positon="304.244 315.5" />
       <Point id="13" Intensity ="1.52941" Positon="142.1 338.577" />
       <Point id="14" Intensity ="1.52941" Positon="297 334.277" />
       <Point id="15" Intensity ="1.41177" Positon="398.916 335.144" />
       <Point id="16" Intensity ="0.709804" Positon="354.768 330.553" />
       <Point id="17" Intensity ="0.678431" Positon="272.584 321" />
       <Point id="18" Intensity ="0.670588" Positon="267.281 374.21" />
       <Point id="19" Intensity ="0.65098" Positon="229.325 334" />
       <Point id="20" Intensity ="0.537255" Positon="200.394 330" />
       <Point id="21" Intensity ="0.537255" Positon="326.394 333" />
       <Point id="22" Intensity ="0.517647" Positon="217.954 335.636" />
       <Point id="23" Intensity ="0.494118" Positon="348 315.5" />
       <Point id="24" Intensity ="0.341176" Positon="299 321" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_59">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="59" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="79.1255"
      SegmentationPoints="347.149 220.678 223.004 220.92 172.723 222.039 348.622 315.264 301.719 314.988 169.815 316.962" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="17.5843" Positon="172.723 222.039" />
       <Point id="1" Intensity ="16.7216" Positon="347.149 220.678" />
       <Point id="2" Intensity ="16.4353" Positon="348.622 315.264" />
       <Point id="3" Intensity ="15.5882" Positon="226.215 390.663" />
       <Point id="4" Intensity ="14.6431" Positon="304.981 391.241" />
       <Point id="5" Intensity ="14.3059" Positon="169.815 316.962" />
       <Point id="6" Intensity ="9.0902" Positon="301.719 314.988" />
       <Point id="7" Intensity ="4.98824" Positon="223.004 220.92" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_60">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="60" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.2196"
      SegmentationPoints="347.196 221.249 223.233 221.585 172.492 222.311 349.449 316.122 299.731 315.632 169.857 317.3" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.0549" Positon="347.196 221.249" />
       <Point id="1" Intensity ="18.0549" Positon="172.492 222.311" />
       <Point id="2" Intensity ="17.9765" Positon="349.449 316.122" />
       <Point id="3" Intensity ="15.9098" Positon="226.243 390.727" />
       <Point id="4" Intensity ="14.1647" Positon="169.857 317.3" />
       <Point id="5" Intensity ="13.302" Positon="304.898 390.876" />
       <Point id="6" Intensity ="11.4157" Positon="299.731 315.632" />
       <Point id="7" Intensity ="6.55295" Positon="223.233 221.585" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_61">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="61" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85.851"
      SegmentationPoints="347.968 221.658 225.573 221.935 172.7 222.614 349.547 316.253 298.229 315.554 169.946 317.668" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.651" Positon="347.968 221.658" />
       <Point id="1" Intensity ="18.4314" Positon="349.547 316.253" />
       <Point id="2" Intensity ="18.1961" Positon="172.7 222.614" />
       <Point id="3" Intensity ="16.9726" Positon="226.094 390.715" />
       <Point id="4" Intensity ="12.1569" Positon="304.753 390.289" />
       <Point id="5" Intensity ="11.8275" Positon="169.946 317.668" />
       <Point id="6" Intensity ="9.91373" Positon="298.229 315.554" />
       <Point id="7" Intensity ="6.83138" Positon="225.573 221.935" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_62">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="62" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="83.353"
      SegmentationPoints="348.825 222.209 226.572 221.899 173.195 222.521 349.863 316.634 297.63 316.221 170.481 317.456" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.9255" Positon="348.825 222.209" />
       <Point id="1" Intensity ="16.6902" Positon="349.863 316.634" />
       <Point id="2" Intensity ="16.1843" Positon="173.195 222.521" />
       <Point id="3" Intensity ="15.9883" Positon="226.022 390.677" />
       <Point id="4" Intensity ="14.902" Positon="170.481 317.456" />
       <Point id="5" Intensity ="13.1373" Positon="304.775 390.532" />
       <Point id="6" Intensity ="8.40001" Positon="297.63 316.221" />
       <Point id="7" Intensity ="5.25098" Positon="226.572 221.899" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_63">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="63" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.9608"
      SegmentationPoints="349.149 222.526 228.62 222.491 173.812 222.759 350.048 316.732 295.023 316.068 170.828 317.452" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.1569" Positon="349.149 222.526" />
       <Point id="1" Intensity ="17.2471" Positon="350.048 316.732" />
       <Point id="2" Intensity ="15.5137" Positon="226.161 390.662" />
       <Point id="3" Intensity ="13.5647" Positon="304.803 390.754" />
       <Point id="4" Intensity ="13.3373" Positon="173.812 222.759" />
       <Point id="5" Intensity ="13.0431" Positon="170.828 317.452" />
       <Point id="6" Intensity ="12.1137" Positon="295.023 316.068" />
       <Point id="7" Intensity ="9.06275" Positon="228.62 222.491" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_64">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="64" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="92.0824"
      SegmentationPoints="349.978 223.057 229.533 222.688 173.447 223.62 350.622 317.537 294.389 316.335 171.713 317.909" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.3569" Positon="173.447 223.62" />
       <Point id="1" Intensity ="20.8941" Positon="349.978 223.057" />
       <Point id="2" Intensity ="18.1176" Positon="350.622 317.537" />
       <Point id="3" Intensity ="15.8274" Positon="171.713 317.909" />
       <Point id="4" Intensity ="15.5529" Positon="226.139 390.668" />
       <Point id="5" Intensity ="12.9333" Positon="304.878 390.82" />
       <Point id="6" Intensity ="10.6471" Positon="294.389 316.335" />
       <Point id="7" Intensity ="5.23922" Positon="229.533 222.688" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_65">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="65" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="93.1373"
      SegmentationPoints="350.42 223.28 232.56 222.741 173.634 223.632 350.692 317.399 293.198 316.614 171.747 318.049" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.3177" Positon="350.42 223.28" />
       <Point id="1" Intensity ="19.3333" Positon="173.634 223.632" />
       <Point id="2" Intensity ="17.3216" Positon="171.747 318.049" />
       <Point id="3" Intensity ="16.9882" Positon="350.692 317.399" />
       <Point id="4" Intensity ="16.7922" Positon="226.104 390.684" />
       <Point id="5" Intensity ="12.9059" Positon="304.762 390.492" />
       <Point id="6" Intensity ="12.1608" Positon="293.198 316.614" />
       <Point id="7" Intensity ="7.01569" Positon="232.56 222.741" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_66">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="66" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.4392"
      SegmentationPoints="350.595 223.626 232.828 223.3 174.085 223.799 351.291 318.177 292.698 316.929 171.467 318.647" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.502" Positon="350.595 223.626" />
       <Point id="1" Intensity ="18.6627" Positon="174.085 223.799" />
       <Point id="2" Intensity ="17.5177" Positon="351.291 318.177" />
       <Point id="3" Intensity ="16.6667" Positon="171.467 318.647" />
       <Point id="4" Intensity ="15.8784" Positon="226.167 390.74" />
       <Point id="5" Intensity ="14.1608" Positon="304.646 390.771" />
       <Point id="6" Intensity ="10.3333" Positon="292.698 316.929" />
       <Point id="7" Intensity ="5.75687" Positon="232.828 223.3" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_67">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="67" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.0118"
      SegmentationPoints="350.341 223.48 235.332 222.919 174.359 223.654 351.49 318.184 292.142 317.196 171.597 318.63" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.4" Positon="350.341 223.48" />
       <Point id="1" Intensity ="18.2314" Positon="174.359 223.654" />
       <Point id="2" Intensity ="17.2196" Positon="351.49 318.184" />
       <Point id="3" Intensity ="15.7529" Positon="226.056 390.734" />
       <Point id="4" Intensity ="15.3804" Positon="171.597 318.63" />
       <Point id="5" Intensity ="13.2079" Positon="304.78 390.745" />
       <Point id="6" Intensity ="10.8667" Positon="292.142 317.196" />
       <Point id="7" Intensity ="6.91373" Positon="235.332 222.919" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_68">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="68" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.9176"
      SegmentationPoints="350.678 223.733 238.124 223 174.48 224.02 352.144 318.803 289.592 317.106 172.447 318.407" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.1098" Positon="350.678 223.733" />
       <Point id="1" Intensity ="19.9333" Positon="172.447 318.407" />
       <Point id="2" Intensity ="18.5686" Positon="352.144 318.803" />
       <Point id="3" Intensity ="18.1294" Positon="174.48 224.02" />
       <Point id="4" Intensity ="15.9529" Positon="226.223 390.582" />
       <Point id="5" Intensity ="11.9843" Positon="304.382 390.043" />
       <Point id="6" Intensity ="9.32941" Positon="289.592 317.106" />
       <Point id="7" Intensity ="2.84706" Positon="238.124 223" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_69">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="69" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="94.0471"
      SegmentationPoints="351.383 224.185 238.214 223.621 175.319 223.996 352.644 319.314 289.106 317.465 172.777 318.48" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.8235" Positon="351.383 224.185" />
       <Point id="1" Intensity ="18.4431" Positon="352.644 319.314" />
       <Point id="2" Intensity ="16.7176" Positon="175.319 223.996" />
       <Point id="3" Intensity ="16.3726" Positon="226.134 390.806" />
       <Point id="4" Intensity ="15.4196" Positon="172.777 318.48" />
       <Point id="5" Intensity ="12.2157" Positon="304.652 390.4" />
       <Point id="6" Intensity ="10.9098" Positon="289.106 317.465" />
       <Point id="7" Intensity ="9.73334" Positon="238.214 223.621" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_70">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="70" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="93.302"
      SegmentationPoints="351.504 224.577 240.251 223.536 175.444 224.205 352.854 319.773 287.906 317.974 173.267 318.687" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.6745" Positon="351.504 224.577" />
       <Point id="1" Intensity ="19.2353" Positon="352.854 319.773" />
       <Point id="2" Intensity ="17.6588" Positon="175.444 224.205" />
       <Point id="3" Intensity ="17.2471" Positon="173.267 318.687" />
       <Point id="4" Intensity ="16.451" Positon="225.915 390.935" />
       <Point id="5" Intensity ="12.7804" Positon="304.876 390.881" />
       <Point id="6" Intensity ="11.5882" Positon="287.906 317.974" />
       <Point id="7" Intensity ="5.89804" Positon="240.251 223.536" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_71">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="71" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.4471"
      SegmentationPoints="351.486 224.383 240.705 223.421 175.478 224.113 352.772 319.393 287.873 317.519 173.283 318.69" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.1137" Positon="351.486 224.383" />
       <Point id="1" Intensity ="19.1529" Positon="352.772 319.393" />
       <Point id="2" Intensity ="16.4941" Positon="173.283 318.69" />
       <Point id="3" Intensity ="16.4902" Positon="175.478 224.113" />
       <Point id="4" Intensity ="16.2706" Positon="226.304 390.583" />
       <Point id="5" Intensity ="13.8706" Positon="304.908 390.913" />
       <Point id="6" Intensity ="8.46667" Positon="287.873 317.519" />
       <Point id="7" Intensity ="4.72941" Positon="240.705 223.421" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_72">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="72" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85"
      SegmentationPoints="352.012 224.698 243.781 223.862 174.954 225.125 353.212 319.788 284.791 317.712 173.406 319.478" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.851" Positon="353.212 319.788" />
       <Point id="1" Intensity ="20.1059" Positon="352.012 224.698" />
       <Point id="2" Intensity ="15.8118" Positon="226.096 390.683" />
       <Point id="3" Intensity ="15.4588" Positon="173.406 319.478" />
       <Point id="4" Intensity ="14.2078" Positon="174.954 225.125" />
       <Point id="5" Intensity ="12.6" Positon="304.727 390.489" />
       <Point id="6" Intensity ="9.16078" Positon="284.791 317.712" />
       <Point id="7" Intensity ="5.21569" Positon="243.781 223.862" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_73">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="73" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="93.549"
      SegmentationPoints="352.796 225.599 244.299 224.482 175.676 225.147 353.36 320.24 284.164 318.501 174.099 319.321" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20" Positon="353.36 320.24" />
       <Point id="1" Intensity ="19.8667" Positon="352.796 225.599" />
       <Point id="2" Intensity ="17.6118" Positon="175.676 225.147" />
       <Point id="3" Intensity ="16.2471" Positon="226.055 390.687" />
       <Point id="4" Intensity ="16.2157" Positon="174.099 319.321" />
       <Point id="5" Intensity ="12.2392" Positon="304.905 390.643" />
       <Point id="6" Intensity ="10.6392" Positon="284.164 318.501" />
       <Point id="7" Intensity ="9.21569" Positon="244.299 224.482" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_74">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="74" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.6392"
      SegmentationPoints="353.48 226.15 247.565 224.405 176.058 225.176 353.539 320.614 281.952 318.709 174.416 319.551" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.8274" Positon="353.48 226.15" />
       <Point id="1" Intensity ="19.9804" Positon="353.539 320.614" />
       <Point id="2" Intensity ="17.2078" Positon="226.103 390.675" />
       <Point id="3" Intensity ="15.7137" Positon="174.416 319.551" />
       <Point id="4" Intensity ="15.0863" Positon="176.058 225.176" />
       <Point id="5" Intensity ="12.9451" Positon="304.726 390.526" />
       <Point id="6" Intensity ="11.3529" Positon="281.952 318.709" />
       <Point id="7" Intensity ="8.67843" Positon="247.565 224.405" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_75">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="75" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.9373"
      SegmentationPoints="353.928 226.496 249 225.209 175.83 225.582 353.724 320.849 280.167 318.813 174.47 320.027" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.3961" Positon="353.928 226.496" />
       <Point id="1" Intensity ="20.1882" Positon="353.724 320.849" />
       <Point id="2" Intensity ="18.0784" Positon="175.83 225.582" />
       <Point id="3" Intensity ="17.2784" Positon="225.826 391.008" />
       <Point id="4" Intensity ="14.651" Positon="174.47 320.027" />
       <Point id="5" Intensity ="13.6392" Positon="304.725 390.651" />
       <Point id="6" Intensity ="6.8902" Positon="280.167 318.813" />
       <Point id="7" Intensity ="4.73334" Positon="249 225.209" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_76">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="76" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="92.1098"
      SegmentationPoints="353.995 226.424 250.839 225.062 176.023 225.693 353.903 320.984 279.149 318.824 174.594 319.983" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.2706" Positon="176.023 225.693" />
       <Point id="1" Intensity ="21.0941" Positon="353.995 226.424" />
       <Point id="2" Intensity ="20.3137" Positon="353.903 320.984" />
       <Point id="3" Intensity ="15.5726" Positon="226.486 390.201" />
       <Point id="4" Intensity ="14.5608" Positon="174.594 319.983" />
       <Point id="5" Intensity ="12.1451" Positon="304.363 390.088" />
       <Point id="6" Intensity ="9.03138" Positon="250.839 225.062" />
       <Point id="7" Intensity ="5.83922" Positon="279.149 318.824" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_77">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="77" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="102.639"
      SegmentationPoints="354.712 226.978 253.905 225 176.334 225.743 354.118 321.193 277.407 319.244 174.4 320.708" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.4314" Positon="176.334 225.743" />
       <Point id="1" Intensity ="22.4275" Positon="354.712 226.978" />
       <Point id="2" Intensity ="21.4667" Positon="354.118 321.193" />
       <Point id="3" Intensity ="18.8353" Positon="174.4 320.708" />
       <Point id="4" Intensity ="15.4196" Positon="226.222 390.586" />
       <Point id="5" Intensity ="12.6196" Positon="304.608 390.53" />
       <Point id="6" Intensity ="9.41569" Positon="277.407 319.244" />
       <Point id="7" Intensity ="8.06275" Positon="253.905 225" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_78">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="78" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="95.0314"
      SegmentationPoints="354.975 227.575 255.334 225.901 176.572 225.962 353.868 321.385 276.288 319.576 174.727 320.796" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.4314" Positon="354.975 227.575" />
       <Point id="1" Intensity ="22.2039" Positon="353.868 321.385" />
       <Point id="2" Intensity ="20.4392" Positon="176.572 225.962" />
       <Point id="3" Intensity ="16.8824" Positon="226.13 390.689" />
       <Point id="4" Intensity ="15.0039" Positon="174.727 320.796" />
       <Point id="5" Intensity ="12.1255" Positon="304.847 390.575" />
       <Point id="6" Intensity ="7.77647" Positon="255.334 225.901" />
       <Point id="7" Intensity ="6.17647" Positon="276.288 319.576" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_79">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="79" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.3686"
      SegmentationPoints="356.2 228.278 257.306 226 176.132 226.944 354.573 321.846 274.405 320 175.134 321.32" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="24.149" Positon="356.2 228.278" />
       <Point id="1" Intensity ="22.4549" Positon="354.573 321.846" />
       <Point id="2" Intensity ="16.4314" Positon="175.134 321.32" />
       <Point id="3" Intensity ="16.1176" Positon="226.121 390.709" />
       <Point id="4" Intensity ="13.902" Positon="176.132 226.944" />
       <Point id="5" Intensity ="12.4863" Positon="304.908 390.727" />
       <Point id="6" Intensity ="7.96863" Positon="257.306 226" />
       <Point id="7" Intensity ="6.46275" Positon="274.405 320" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_80">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="80" />
    <Output SegmentationSuccess="0" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="24.4196" Positon="356.374 228.267" />
       <Point id="1" Intensity ="23.3529" Positon="176.598 227.558" />
       <Point id="2" Intensity ="21.7412" Positon="354.912 322.051" />
       <Point id="3" Intensity ="20.0431" Positon="176.017 321.644" />
       <Point id="4" Intensity ="15.9529" Positon="226.265 390.583" />
       <Point id="5" Intensity ="11.9059" Positon="304.762 390.513" />
       <Point id="6" Intensity ="5.11765" Positon="274.375 319.906" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_81">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="81" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="76.6863"
      SegmentationPoints="356.23 228.383 260.006 227 176.516 227.611 354.965 322.035 274.422 320.744 176.666 321.512" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="25.0039" Positon="356.23 228.383" />
       <Point id="1" Intensity ="21.9843" Positon="354.965 322.035" />
       <Point id="2" Intensity ="16.3804" Positon="225.777 391.018" />
       <Point id="3" Intensity ="12.8118" Positon="304.782 390.622" />
       <Point id="4" Intensity ="10.9922" Positon="274.422 320.744" />
       <Point id="5" Intensity ="8.50588" Positon="260.006 227" />
       <Point id="6" Intensity ="6" Positon="176.516 227.611" />
       <Point id="7" Intensity ="4.2" Positon="176.666 321.512" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_82">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="82" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="96.7412"
      SegmentationPoints="357.34 229.939 261.25 228.096 179.658 227.847 356.59 324.339 274.397 321.894 177.766 322.879" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.8549" Positon="357.34 229.939" />
       <Point id="1" Intensity ="20.5608" Positon="179.658 227.847" />
       <Point id="2" Intensity ="19.2745" Positon="356.59 324.339" />
       <Point id="3" Intensity ="18.051" Positon="177.766 322.879" />
       <Point id="4" Intensity ="16.3451" Positon="226.171 390.677" />
       <Point id="5" Intensity ="14.3922" Positon="304.796 390.885" />
       <Point id="6" Intensity ="7.71372" Positon="274.397 321.894" />
       <Point id="7" Intensity ="7.28627" Positon="261.25 228.096" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_83">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="83" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.2785"
      SegmentationPoints="357.759 230.795 265.875 229 179.697 228.692 357.267 325.272 272.754 322.674 177.996 323.488" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.3961" Positon="357.759 230.795" />
       <Point id="1" Intensity ="19.9137" Positon="179.697 228.692" />
       <Point id="2" Intensity ="19.5216" Positon="357.267 325.272" />
       <Point id="3" Intensity ="15.9882" Positon="226.086 390.71" />
       <Point id="4" Intensity ="15.3569" Positon="177.996 323.488" />
       <Point id="5" Intensity ="11.0981" Positon="304.545 390.254" />
       <Point id="6" Intensity ="5.1098" Positon="272.754 322.674" />
       <Point id="7" Intensity ="4.98039" Positon="265.875 229" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_84">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="84" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.451"
      SegmentationPoints="357.917 230.895 267.559 229.356 181.032 228.898 357.512 325.432 270.629 323 178.065 324.543" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.8118" Positon="357.917 230.895" />
       <Point id="1" Intensity ="22.7765" Positon="181.032 228.898" />
       <Point id="2" Intensity ="20.4235" Positon="357.512 325.432" />
       <Point id="3" Intensity ="16.0549" Positon="226.104 390.698" />
       <Point id="4" Intensity ="14.7529" Positon="178.065 324.543" />
       <Point id="5" Intensity ="13.2863" Positon="304.934 390.63" />
       <Point id="6" Intensity ="4.98039" Positon="270.629 323" />
       <Point id="7" Intensity ="2.70588" Positon="267.559 229.356" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_85">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="85" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.1137"
      SegmentationPoints="357.966 231.578 268.848 230 180.622 229.612 357.566 326.055 268.429 323.874 178.459 324.804" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.4078" Positon="357.966 231.578" />
       <Point id="1" Intensity ="20.749" Positon="357.566 326.055" />
       <Point id="2" Intensity ="18.9647" Positon="180.622 229.612" />
       <Point id="3" Intensity ="16.3647" Positon="226.033 390.724" />
       <Point id="4" Intensity ="15.1765" Positon="178.459 324.804" />
       <Point id="5" Intensity ="13.2235" Positon="304.681 390.834" />
       <Point id="6" Intensity ="6.41569" Positon="268.429 323.874" />
       <Point id="7" Intensity ="5.4" Positon="268.848 230" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_86">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="86" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.8196"
      SegmentationPoints="357.537 231.612 270.456 231 180.782 229.836 357.649 326.25 268.038 324.711 178.641 324.799" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.0314" Positon="357.537 231.612" />
       <Point id="1" Intensity ="21.8941" Positon="357.649 326.25" />
       <Point id="2" Intensity ="21.7059" Positon="180.782 229.836" />
       <Point id="3" Intensity ="15.749" Positon="178.641 324.799" />
       <Point id="4" Intensity ="14.902" Positon="226.466 390.388" />
       <Point id="5" Intensity ="12.9843" Positon="304.66 390.854" />
       <Point id="6" Intensity ="6.50588" Positon="268.038 324.711" />
       <Point id="7" Intensity ="1.93333" Positon="270.456 231" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_87">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="87" />
    <Output SegmentationSuccess="0" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.3843" Positon="357.441 231.662" />
       <Point id="1" Intensity ="22.098" Positon="180.611 229.964" />
       <Point id="2" Intensity ="21.6745" Positon="357.573 326.298" />
       <Point id="3" Intensity ="16.4745" Positon="225.765 391.007" />
       <Point id="4" Intensity ="15.9098" Positon="178.513 324.981" />
       <Point id="5" Intensity ="13.9412" Positon="304.711 390.538" />
       <Point id="6" Intensity ="4.85882" Positon="267.08 324.336" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_88">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="88" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.4824"
      SegmentationPoints="357.486 231.853 271.551 231 180.505 230.21 357.713 326.432 265.662 324.87 178.415 325.208" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.1137" Positon="357.486 231.853" />
       <Point id="1" Intensity ="21.3294" Positon="357.713 326.432" />
       <Point id="2" Intensity ="19" Positon="180.505 230.21" />
       <Point id="3" Intensity ="17.0784" Positon="225.732 391.011" />
       <Point id="4" Intensity ="13.5451" Positon="178.415 325.208" />
       <Point id="5" Intensity ="12.753" Positon="304.797 390.588" />
       <Point id="6" Intensity ="7.68235" Positon="265.662 324.87" />
       <Point id="7" Intensity ="6.81177" Positon="271.551 231" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_89">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="89" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.451"
      SegmentationPoints="357.56 231.831 273.614 230 180.289 230.241 357.7 326.634 264.354 324.558 178.51 325.364" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.7686" Positon="357.56 231.831" />
       <Point id="1" Intensity ="19.0863" Positon="357.7 326.634" />
       <Point id="2" Intensity ="18.8392" Positon="180.289 230.241" />
       <Point id="3" Intensity ="15.851" Positon="226.18 390.647" />
       <Point id="4" Intensity ="13.3647" Positon="178.51 325.364" />
       <Point id="5" Intensity ="13.2353" Positon="304.864 390.812" />
       <Point id="6" Intensity ="5.43922" Positon="264.354 324.558" />
       <Point id="7" Intensity ="4.95294" Positon="273.614 230" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_90">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="90" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.8785"
      SegmentationPoints="357.397 231.936 274.632 231 180.609 230.66 357.794 326.747 262.274 324.884 179.127 325.264" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.1451" Positon="357.397 231.936" />
       <Point id="1" Intensity ="19.898" Positon="357.794 326.747" />
       <Point id="2" Intensity ="18.9412" Positon="180.609 230.66" />
       <Point id="3" Intensity ="16.2823" Positon="226.17 390.638" />
       <Point id="4" Intensity ="14.7765" Positon="179.127 325.264" />
       <Point id="5" Intensity ="13.2863" Positon="304.929 390.814" />
       <Point id="6" Intensity ="10.8157" Positon="274.632 231" />
       <Point id="7" Intensity ="6.30196" Positon="262.274 324.884" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_91">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="91" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.2941"
      SegmentationPoints="357.811 232.623 275.713 231 179.966 230.938 357.618 327.227 261.166 324.911 179.252 325.452" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.2431" Positon="357.618 327.227" />
       <Point id="1" Intensity ="19.502" Positon="357.811 232.623" />
       <Point id="2" Intensity ="16.6784" Positon="226.113 390.729" />
       <Point id="3" Intensity ="15.7961" Positon="179.966 230.938" />
       <Point id="4" Intensity ="14.5647" Positon="179.252 325.452" />
       <Point id="5" Intensity ="13.3451" Positon="304.8 390.623" />
       <Point id="6" Intensity ="11.5059" Positon="275.713 231" />
       <Point id="7" Intensity ="5.68236" Positon="261.166 324.911" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_92">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="92" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.349"
      SegmentationPoints="357.241 231.966 276.528 230.854 180.589 230.687 357.696 326.838 260.724 324.76 179.497 325.337" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.5843" Positon="180.589 230.687" />
       <Point id="1" Intensity ="18.5059" Positon="357.696 326.838" />
       <Point id="2" Intensity ="18.3647" Positon="357.241 231.966" />
       <Point id="3" Intensity ="16.6745" Positon="179.497 325.337" />
       <Point id="4" Intensity ="16.298" Positon="225.878 390.983" />
       <Point id="5" Intensity ="12.3569" Positon="304.896 390.673" />
       <Point id="6" Intensity ="7.92157" Positon="260.724 324.76" />
       <Point id="7" Intensity ="5.29804" Positon="276.528 230.854" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_93">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="93" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.349"
      SegmentationPoints="356.904 232.625 277.779 231.06 180.099 230.851 357.276 327.034 258.531 324.948 179.076 325.571" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.5686" Positon="357.276 327.034" />
       <Point id="1" Intensity ="19.4706" Positon="356.904 232.625" />
       <Point id="2" Intensity ="18.2824" Positon="180.099 230.851" />
       <Point id="3" Intensity ="16.5765" Positon="226.222 390.637" />
       <Point id="4" Intensity ="16.4353" Positon="179.076 325.571" />
       <Point id="5" Intensity ="12.6549" Positon="304.677 390.439" />
       <Point id="6" Intensity ="9.37648" Positon="277.779 231.06" />
       <Point id="7" Intensity ="4.21569" Positon="258.531 324.948" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_94">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="94" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85.0118"
      SegmentationPoints="357.262 232.98 279.919 231.063 180.031 231.384 357.347 327.485 257.053 325.192 178.759 326.384" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.5373" Positon="357.262 232.98" />
       <Point id="1" Intensity ="20.3294" Positon="180.031 231.384" />
       <Point id="2" Intensity ="19.7255" Positon="357.347 327.485" />
       <Point id="3" Intensity ="16.7059" Positon="225.793 390.965" />
       <Point id="4" Intensity ="13.851" Positon="178.759 326.384" />
       <Point id="5" Intensity ="13.353" Positon="304.903 390.97" />
       <Point id="6" Intensity ="5.37255" Positon="279.919 231.063" />
       <Point id="7" Intensity ="4.19608" Positon="257.053 325.192" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_95">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="95" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.9882"
      SegmentationPoints="357.267 232.976 281.489 231.379 180.126 231.451 357.391 327.419 255.04 325 178.795 326.539" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.1255" Positon="357.267 232.976" />
       <Point id="1" Intensity ="20.1804" Positon="357.391 327.419" />
       <Point id="2" Intensity ="18.851" Positon="180.126 231.451" />
       <Point id="3" Intensity ="15.7608" Positon="226.209 390.582" />
       <Point id="4" Intensity ="14.0275" Positon="178.795 326.539" />
       <Point id="5" Intensity ="13.6902" Positon="304.896 390.835" />
       <Point id="6" Intensity ="7.30981" Positon="281.489 231.379" />
       <Point id="7" Intensity ="3.49412" Positon="255.04 325" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_96">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="96" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="81.2235"
      SegmentationPoints="357.193 233.025 281.002 231.256 180.043 231.542 357.414 328.024 254.733 325.112 178.717 327.085" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.098" Positon="357.414 328.024" />
       <Point id="1" Intensity ="18.8196" Positon="180.043 231.542" />
       <Point id="2" Intensity ="17.8157" Positon="357.193 233.025" />
       <Point id="3" Intensity ="16.4235" Positon="226.174 390.632" />
       <Point id="4" Intensity ="15.1726" Positon="178.717 327.085" />
       <Point id="5" Intensity ="13.5412" Positon="304.712 390.51" />
       <Point id="6" Intensity ="5.38432" Positon="281.002 231.256" />
       <Point id="7" Intensity ="3.93334" Positon="254.733 325.112" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_97">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="97" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="81.2196"
      SegmentationPoints="357.759 233.71 284.066 231.695 180.525 231.574 357.438 328.255 252.698 325.617 178.832 327.178" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.0157" Positon="357.438 328.255" />
       <Point id="1" Intensity ="17.8627" Positon="180.525 231.574" />
       <Point id="2" Intensity ="16.8235" Positon="225.993 390.742" />
       <Point id="3" Intensity ="15.702" Positon="178.832 327.178" />
       <Point id="4" Intensity ="15.349" Positon="357.759 233.71" />
       <Point id="5" Intensity ="12.9765" Positon="304.738 390.523" />
       <Point id="6" Intensity ="6.14902" Positon="284.066 231.695" />
       <Point id="7" Intensity ="5.14118" Positon="252.698 325.617" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_98">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="98" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.8314"
      SegmentationPoints="357.549 234.232 285.151 232.694 180.84 232.345 357.599 328.672 250.385 326.658 178.076 328.608" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.8824" Positon="357.599 328.672" />
       <Point id="1" Intensity ="18.8706" Positon="180.84 232.345" />
       <Point id="2" Intensity ="17.8118" Positon="357.549 234.232" />
       <Point id="3" Intensity ="15.6588" Positon="226.493 390.277" />
       <Point id="4" Intensity ="13.8863" Positon="304.77 390.549" />
       <Point id="5" Intensity ="13.8392" Positon="178.076 328.608" />
       <Point id="6" Intensity ="10.2353" Positon="285.151 232.694" />
       <Point id="7" Intensity ="9.19215" Positon="250.385 326.658" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_99">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="99" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.2157"
      SegmentationPoints="356.983 234.082 286.214 232.817 180.296 232.619 357.29 328.658 249.569 326.52 178.124 328.608" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.9647" Positon="180.296 232.619" />
       <Point id="1" Intensity ="18.7294" Positon="357.29 328.658" />
       <Point id="2" Intensity ="17.1098" Positon="356.983 234.082" />
       <Point id="3" Intensity ="15.502" Positon="226.202 390.641" />
       <Point id="4" Intensity ="14.4745" Positon="178.124 328.608" />
       <Point id="5" Intensity ="13.149" Positon="304.885 390.844" />
       <Point id="6" Intensity ="10.2471" Positon="286.214 232.817" />
       <Point id="7" Intensity ="9.6902" Positon="249.569 326.52" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_100">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="100" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.2078"
      SegmentationPoints="356.537 234.28 287.689 233.1 179.796 233.037 357.11 328.892 247.32 327.141 178.24 328.683" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.7216" Positon="357.11 328.892" />
       <Point id="1" Intensity ="19.2784" Positon="179.796 233.037" />
       <Point id="2" Intensity ="18.1216" Positon="356.537 234.28" />
       <Point id="3" Intensity ="16.5451" Positon="226.064 390.678" />
       <Point id="4" Intensity ="15.5569" Positon="178.24 328.683" />
       <Point id="5" Intensity ="13.2079" Positon="304.787 390.533" />
       <Point id="6" Intensity ="8.40392" Positon="287.689 233.1" />
       <Point id="7" Intensity ="8.12549" Positon="247.32 327.141" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_101">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="101" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85.9726"
      SegmentationPoints="356.911 234.826 288.979 233.399 179.982 233.134 357.084 329.063 246.26 327.321 178.234 328.766" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.502" Positon="356.911 234.826" />
       <Point id="1" Intensity ="17.7412" Positon="179.982 233.134" />
       <Point id="2" Intensity ="17.7137" Positon="357.084 329.063" />
       <Point id="3" Intensity ="16.7412" Positon="226.064 390.837" />
       <Point id="4" Intensity ="15.9059" Positon="178.234 328.766" />
       <Point id="5" Intensity ="12.6" Positon="304.652 390.379" />
       <Point id="6" Intensity ="8.41568" Positon="246.26 327.321" />
       <Point id="7" Intensity ="7.69412" Positon="288.979 233.399" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_102">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="102" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85.7098"
      SegmentationPoints="357.033 234.846 289.491 233.374 179.883 233.297 356.996 329.159 245.693 327.142 178.298 328.848" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.1804" Positon="356.996 329.159" />
       <Point id="1" Intensity ="17.9647" Positon="357.033 234.846" />
       <Point id="2" Intensity ="17.4078" Positon="179.883 233.297" />
       <Point id="3" Intensity ="16.0431" Positon="226.127 390.579" />
       <Point id="4" Intensity ="15.1059" Positon="178.298 328.848" />
       <Point id="5" Intensity ="13.3686" Positon="304.791 390.837" />
       <Point id="6" Intensity ="8.95687" Positon="289.491 233.374" />
       <Point id="7" Intensity ="8.09412" Positon="245.693 327.142" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_103">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="103" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.7137"
      SegmentationPoints="356.985 234.998 290.422 233.521 179.83 233.185 356.978 329.122 245.642 327.021 178.126 328.881" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="17.9608" Positon="356.985 234.998" />
       <Point id="1" Intensity ="17.5882" Positon="179.83 233.185" />
       <Point id="2" Intensity ="17.3451" Positon="356.978 329.122" />
       <Point id="3" Intensity ="16.2784" Positon="226.109 390.672" />
       <Point id="4" Intensity ="15.1451" Positon="178.126 328.881" />
       <Point id="5" Intensity ="14.6863" Positon="304.735 390.832" />
       <Point id="6" Intensity ="9.27452" Positon="290.422 233.521" />
       <Point id="7" Intensity ="7.4" Positon="245.642 327.021" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_104">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="104" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.9255"
      SegmentationPoints="356.866 234.981 291.342 233.564 179.662 233.316 356.799 328.992 243.614 327.239 178.09 328.907" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.1804" Positon="356.866 234.981" />
       <Point id="1" Intensity ="18.1686" Positon="356.799 328.992" />
       <Point id="2" Intensity ="17.8588" Positon="179.662 233.316" />
       <Point id="3" Intensity ="16.4863" Positon="226.074 390.609" />
       <Point id="4" Intensity ="16.0981" Positon="178.09 328.907" />
       <Point id="5" Intensity ="12.3451" Positon="304.899 390.669" />
       <Point id="6" Intensity ="9.06275" Positon="291.342 233.564" />
       <Point id="7" Intensity ="5.55686" Positon="243.614 327.239" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_105">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="105" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="87.3294"
      SegmentationPoints="356.861 235.066 292.74 233.778 179.313 233.537 356.863 329.344 242.07 327.623 177.971 329.132" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.2039" Positon="356.863 329.344" />
       <Point id="1" Intensity ="17.6784" Positon="356.861 235.066" />
       <Point id="2" Intensity ="16.702" Positon="225.673 391.143" />
       <Point id="3" Intensity ="16.6353" Positon="179.313 233.537" />
       <Point id="4" Intensity ="15.3333" Positon="177.971 329.132" />
       <Point id="5" Intensity ="11.3333" Positon="304.789 390.473" />
       <Point id="6" Intensity ="10.1059" Positon="242.07 327.623" />
       <Point id="7" Intensity ="8.37255" Positon="292.74 233.778" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_106">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="106" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.1843"
      SegmentationPoints="356.732 235.036 292.897 233.722 179.192 233.783 356.786 329.378 241.085 327.755 178.227 329.091" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.6863" Positon="356.786 329.378" />
       <Point id="1" Intensity ="19.4706" Positon="179.192 233.783" />
       <Point id="2" Intensity ="16.7294" Positon="356.732 235.036" />
       <Point id="3" Intensity ="16.0432" Positon="226.104 390.723" />
       <Point id="4" Intensity ="13.6628" Positon="178.227 329.091" />
       <Point id="5" Intensity ="12.9608" Positon="304.705 390.7" />
       <Point id="6" Intensity ="8.89804" Positon="241.085 327.755" />
       <Point id="7" Intensity ="4.73725" Positon="292.897 233.722" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_107">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="107" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="79.1882"
      SegmentationPoints="356.789 235.089 296.386 234 179.124 233.95 356.791 329.341 239.659 327.738 178.326 329.136" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.5412" Positon="179.124 233.95" />
       <Point id="1" Intensity ="19.1843" Positon="356.791 329.341" />
       <Point id="2" Intensity ="17.7333" Positon="356.789 235.089" />
       <Point id="3" Intensity ="15.5726" Positon="226.616 390.239" />
       <Point id="4" Intensity ="13.4078" Positon="178.326 329.136" />
       <Point id="5" Intensity ="13.2902" Positon="304.98 391.032" />
       <Point id="6" Intensity ="6.30589" Positon="239.659 327.738" />
       <Point id="7" Intensity ="3.01569" Positon="296.386 234" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_108">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="108" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="83.3294"
      SegmentationPoints="356.594 235.144 297.493 233.766 178.871 233.826 356.816 329.46 238.209 327.514 178.163 329.123" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.0941" Positon="356.816 329.46" />
       <Point id="1" Intensity ="17.8" Positon="178.871 233.826" />
       <Point id="2" Intensity ="16.9882" Positon="356.594 235.144" />
       <Point id="3" Intensity ="15.9608" Positon="226.099 390.645" />
       <Point id="4" Intensity ="13.9177" Positon="178.163 329.123" />
       <Point id="5" Intensity ="13.4196" Positon="304.899 390.907" />
       <Point id="6" Intensity ="8.43921" Positon="238.209 327.514" />
       <Point id="7" Intensity ="4.0902" Positon="297.493 233.766" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_109">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="109" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.2392"
      SegmentationPoints="356.487 234.942 298.201 233.847 178.553 234.121 356.639 329.145 237.2 327.796 178.173 329.21" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.0549" Positon="356.639 329.145" />
       <Point id="1" Intensity ="19.5176" Positon="178.553 234.121" />
       <Point id="2" Intensity ="17.102" Positon="356.487 234.942" />
       <Point id="3" Intensity ="16.5216" Positon="226.122 390.726" />
       <Point id="4" Intensity ="13.5686" Positon="178.173 329.21" />
       <Point id="5" Intensity ="12.0275" Positon="304.414 390.357" />
       <Point id="6" Intensity ="8.47059" Positon="237.2 327.796" />
       <Point id="7" Intensity ="7.52549" Positon="298.201 233.847" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_110">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="110" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.1333"
      SegmentationPoints="356.953 235.325 298.63 233.913 178.812 234.072 356.735 329.384 235.943 327.961 178.424 329.299" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.3255" Positon="356.735 329.384" />
       <Point id="1" Intensity ="18.6667" Positon="178.812 234.072" />
       <Point id="2" Intensity ="17.0314" Positon="356.953 235.325" />
       <Point id="3" Intensity ="16.3765" Positon="226.132 390.687" />
       <Point id="4" Intensity ="14.4392" Positon="178.424 329.299" />
       <Point id="5" Intensity ="12.4275" Positon="304.77 390.755" />
       <Point id="6" Intensity ="8.72942" Positon="298.63 233.913" />
       <Point id="7" Intensity ="6.94118" Positon="235.943 327.961" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_111">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="111" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="87.4118"
      SegmentationPoints="356.621 235.198 299.013 233.979 178.845 234.246 356.913 329.544 235.277 327.965 178.568 329.522" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.7137" Positon="356.913 329.544" />
       <Point id="1" Intensity ="19.4431" Positon="178.845 234.246" />
       <Point id="2" Intensity ="17.3608" Positon="356.621 235.198" />
       <Point id="3" Intensity ="15.7137" Positon="226.083 390.772" />
       <Point id="4" Intensity ="13.9608" Positon="304.689 391.019" />
       <Point id="5" Intensity ="12.9059" Positon="178.568 329.522" />
       <Point id="6" Intensity ="10.149" Positon="299.013 233.979" />
       <Point id="7" Intensity ="6.83922" Positon="235.277 327.965" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_112">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="112" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.7647"
      SegmentationPoints="357.143 235.908 300.573 234.441 179.039 234.462 357.338 330.115 234.982 328.15 178.868 329.815" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.6549" Positon="357.143 235.908" />
       <Point id="1" Intensity ="19.2353" Positon="357.338 330.115" />
       <Point id="2" Intensity ="19" Positon="179.039 234.462" />
       <Point id="3" Intensity ="16.5294" Positon="226.036 390.748" />
       <Point id="4" Intensity ="16.1882" Positon="178.868 329.815" />
       <Point id="5" Intensity ="12.2745" Positon="304.69 390.328" />
       <Point id="6" Intensity ="8.58039" Positon="300.573 234.441" />
       <Point id="7" Intensity ="7.10589" Positon="234.982 328.15" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_113">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="113" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85.7255"
      SegmentationPoints="357.507 236.695 302.042 235.495 179.555 235.877 357.655 330.629 233.769 329.615 178.744 331.836" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.7961" Positon="179.555 235.877" />
       <Point id="1" Intensity ="20" Positon="357.507 236.695" />
       <Point id="2" Intensity ="16.4353" Positon="226.243 390.558" />
       <Point id="3" Intensity ="16.2863" Positon="357.655 330.629" />
       <Point id="4" Intensity ="12.8745" Positon="304.62 390.346" />
       <Point id="5" Intensity ="11.3216" Positon="178.744 331.836" />
       <Point id="6" Intensity ="9.46667" Positon="302.042 235.495" />
       <Point id="7" Intensity ="6.85491" Positon="233.769 329.615" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_114">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="114" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.6432"
      SegmentationPoints="358.528 238.01 303.416 236.34 180.19 236.191 357.728 331.392 233.129 330.46 179.677 331.687" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.4039" Positon="358.528 238.01" />
       <Point id="1" Intensity ="21.0471" Positon="180.19 236.191" />
       <Point id="2" Intensity ="16.9294" Positon="357.728 331.392" />
       <Point id="3" Intensity ="15.0549" Positon="226.217 390.517" />
       <Point id="4" Intensity ="14.5098" Positon="179.677 331.687" />
       <Point id="5" Intensity ="12.4235" Positon="304.747 390.775" />
       <Point id="6" Intensity ="6.50196" Positon="233.129 330.46" />
       <Point id="7" Intensity ="6.25098" Positon="303.416 236.34" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_115">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="115" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.8392"
      SegmentationPoints="358.813 238.131 305.026 236.565 180.414 236.457 358.001 331.777 232.606 330.488 179.936 331.762" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.8902" Positon="358.813 238.131" />
       <Point id="1" Intensity ="19.3059" Positon="180.414 236.457" />
       <Point id="2" Intensity ="14.8549" Positon="226.352 390.393" />
       <Point id="3" Intensity ="14.4863" Positon="358.001 331.777" />
       <Point id="4" Intensity ="13.8118" Positon="304.951 391.009" />
       <Point id="5" Intensity ="13.3726" Positon="179.936 331.762" />
       <Point id="6" Intensity ="11.498" Positon="305.026 236.565" />
       <Point id="7" Intensity ="6.28628" Positon="232.606 330.488" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_116">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="116" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="83.702"
      SegmentationPoints="358.84 237.918 305.147 236.127 180.373 236.408 358.569 331.817 232.233 330.234 180.023 331.951" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.4275" Positon="358.84 237.918" />
       <Point id="1" Intensity ="18.7608" Positon="180.373 236.408" />
       <Point id="2" Intensity ="15.5137" Positon="226.124 390.678" />
       <Point id="3" Intensity ="14.3765" Positon="180.023 331.951" />
       <Point id="4" Intensity ="13.6627" Positon="358.569 331.817" />
       <Point id="5" Intensity ="13.5804" Positon="304.801 390.713" />
       <Point id="6" Intensity ="7.73726" Positon="305.147 236.127" />
       <Point id="7" Intensity ="5.73725" Positon="232.233 330.234" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_117">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="117" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.7765"
      SegmentationPoints="359.164 238.096 305.654 236.134 181.041 236.505 358.851 331.978 230.686 330.593 180.807 331.955" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.0392" Positon="359.164 238.096" />
       <Point id="1" Intensity ="21.5647" Positon="181.041 236.505" />
       <Point id="2" Intensity ="16.8039" Positon="225.927 390.949" />
       <Point id="3" Intensity ="16" Positon="358.851 331.978" />
       <Point id="4" Intensity ="15.8353" Positon="180.807 331.955" />
       <Point id="5" Intensity ="11.2392" Positon="304.613 390.245" />
       <Point id="6" Intensity ="7.13334" Positon="230.686 330.593" />
       <Point id="7" Intensity ="6.20392" Positon="305.654 236.134" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_118">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="118" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.5098"
      SegmentationPoints="359.403 238.178 307.741 236.412 181.023 236.519 358.913 331.936 229.432 330.743 180.809 331.931" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.3647" Positon="359.403 238.178" />
       <Point id="1" Intensity ="20.8431" Positon="181.023 236.519" />
       <Point id="2" Intensity ="17.2902" Positon="358.913 331.936" />
       <Point id="3" Intensity ="15.851" Positon="226.3 390.625" />
       <Point id="4" Intensity ="15.5255" Positon="180.809 331.931" />
       <Point id="5" Intensity ="14.0314" Positon="304.913 390.877" />
       <Point id="6" Intensity ="8.99216" Positon="229.432 330.743" />
       <Point id="7" Intensity ="5.49412" Positon="307.741 236.412" />
       <Point id="8" Intensity ="1.40784" Positon="263.9 353" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_119">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="119" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="55.5334"
      SegmentationPoints="358.542 237.766 309.054 235.759 178.752 236.96 358.045 331.636 227.597 329.913 180.165 331.736" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="17.0118" Positon="225.844 390.992" />
       <Point id="1" Intensity ="14.6824" Positon="358.045 331.636" />
       <Point id="2" Intensity ="13.498" Positon="304.881 390.987" />
       <Point id="3" Intensity ="13.3726" Positon="358.542 237.766" />
       <Point id="4" Intensity ="9.4353" Positon="180.165 331.736" />
       <Point id="5" Intensity ="8.36079" Positon="178.752 236.96" />
       <Point id="6" Intensity ="7.71764" Positon="263.006 349.68" />
       <Point id="7" Intensity ="5.34118" Positon="264.754 321.578" />
       <Point id="8" Intensity ="5.31765" Positon="309.054 235.759" />
       <Point id="9" Intensity ="4.36471" Positon="227.597 329.913" />
       <Point id="10" Intensity ="2.04314" Positon="327.919 351.946" />
       <Point id="11" Intensity ="0.568627" Positon="316 353" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_120">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="120" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="82.1177"
      SegmentationPoints="357.361 238.695 307.791 237.265 178.119 237.345 357.086 332.693 226.896 331.007 179.18 332.382" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.9726" Positon="357.361 238.695" />
       <Point id="1" Intensity ="18.2235" Positon="357.086 332.693" />
       <Point id="2" Intensity ="15.5451" Positon="226.051 390.843" />
       <Point id="3" Intensity ="15.2471" Positon="178.119 237.345" />
       <Point id="4" Intensity ="13.5059" Positon="305.105 391.055" />
       <Point id="5" Intensity ="12.5765" Positon="179.18 332.382" />
       <Point id="6" Intensity ="9.76471" Positon="307.791 237.265" />
       <Point id="7" Intensity ="6.33333" Positon="226.896 331.007" />
       <Point id="8" Intensity ="4.48628" Positon="263.426 350.762" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_121">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="121" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.9334"
      SegmentationPoints="357.809 238.266 306.467 236.624 178.215 237.051 356.998 331.91 227.972 330.659 178.59 332.493" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.7412" Positon="357.809 238.266" />
       <Point id="1" Intensity ="19.0157" Positon="178.215 237.051" />
       <Point id="2" Intensity ="17.1726" Positon="356.998 331.91" />
       <Point id="3" Intensity ="16.149" Positon="225.963 390.802" />
       <Point id="4" Intensity ="14.7961" Positon="178.59 332.493" />
       <Point id="5" Intensity ="13.2745" Positon="305.006 390.935" />
       <Point id="6" Intensity ="10.5686" Positon="306.467 236.624" />
       <Point id="7" Intensity ="5.63922" Positon="227.972 330.659" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_122">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="122" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.7569"
      SegmentationPoints="357.605 238.155 304.223 236.483 178.423 236.731 356.832 332.064 229.687 330.608 178.116 332.467" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.4824" Positon="357.605 238.155" />
       <Point id="1" Intensity ="20.2118" Positon="178.423 236.731" />
       <Point id="2" Intensity ="17.1216" Positon="356.832 332.064" />
       <Point id="3" Intensity ="15.7412" Positon="226.17 390.634" />
       <Point id="4" Intensity ="13.5177" Positon="178.116 332.467" />
       <Point id="5" Intensity ="12.498" Positon="304.706 390.458" />
       <Point id="6" Intensity ="8.98432" Positon="304.223 236.483" />
       <Point id="7" Intensity ="8.43922" Positon="229.687 330.608" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_123">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="123" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.3961"
      SegmentationPoints="357.413 237.652 302.015 235.947 178.548 236.471 356.722 331.484 231.904 330.24 177.879 332.172" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.3294" Positon="357.413 237.652" />
       <Point id="1" Intensity ="19.8" Positon="178.548 236.471" />
       <Point id="2" Intensity ="16.5608" Positon="356.722 331.484" />
       <Point id="3" Intensity ="15.6353" Positon="226.165 390.564" />
       <Point id="4" Intensity ="14.2392" Positon="177.879 332.172" />
       <Point id="5" Intensity ="11.7882" Positon="304.69 390.425" />
       <Point id="6" Intensity ="7.76863" Positon="231.904 330.24" />
       <Point id="7" Intensity ="7.69804" Positon="302.015 235.947" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_124">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="124" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85.6941"
      SegmentationPoints="357.429 237.88 301.132 236.088 178.784 236.006 356.541 331.328 232.375 330.137 178.106 331.676" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.9922" Positon="357.429 237.88" />
       <Point id="1" Intensity ="17.9883" Positon="178.784 236.006" />
       <Point id="2" Intensity ="16.9333" Positon="178.106 331.676" />
       <Point id="3" Intensity ="16.2627" Positon="226.178 390.596" />
       <Point id="4" Intensity ="15.2941" Positon="356.541 331.328" />
       <Point id="5" Intensity ="13.1961" Positon="304.686 390.949" />
       <Point id="6" Intensity ="7.88627" Positon="301.132 236.088" />
       <Point id="7" Intensity ="6.6" Positon="232.375 330.137" />
       <Point id="8" Intensity ="0.909804" Positon="194 229" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_125">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="125" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.2275"
      SegmentationPoints="357.457 236.838 301.716 235.083 178.464 235.248 356.644 330.435 232.976 329.388 178.162 330.573" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.7412" Positon="356.644 330.435" />
       <Point id="1" Intensity ="18.9294" Positon="178.464 235.248" />
       <Point id="2" Intensity ="17.0784" Positon="178.162 330.573" />
       <Point id="3" Intensity ="16.2706" Positon="357.457 236.838" />
       <Point id="4" Intensity ="14.4549" Positon="226.228 390.714" />
       <Point id="5" Intensity ="13.6196" Positon="304.767 390.703" />
       <Point id="6" Intensity ="7.12549" Positon="301.716 235.083" />
       <Point id="7" Intensity ="7.08236" Positon="232.976 329.388" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_126">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="126" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.753"
      SegmentationPoints="356.019 235.798 300.444 234.552 178.429 234.617 356.628 330.292 233.954 328.518 178.138 329.914" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.3255" Positon="356.019 235.798" />
       <Point id="1" Intensity ="20.9373" Positon="356.628 330.292" />
       <Point id="2" Intensity ="18.6667" Positon="178.429 234.617" />
       <Point id="3" Intensity ="17.7725" Positon="225.883 390.999" />
       <Point id="4" Intensity ="13.6549" Positon="178.138 329.914" />
       <Point id="5" Intensity ="12.7098" Positon="304.486 390.209" />
       <Point id="6" Intensity ="7.22745" Positon="233.954 328.518" />
       <Point id="7" Intensity ="5.94118" Positon="300.444 234.552" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_127">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="127" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.2235"
      SegmentationPoints="356.39 235.551 299.583 234.166 178.491 234.44 356.824 329.829 235.083 328.064 178.317 329.439" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.3216" Positon="356.39 235.551" />
       <Point id="1" Intensity ="20.4941" Positon="178.491 234.44" />
       <Point id="2" Intensity ="17.3098" Positon="356.824 329.829" />
       <Point id="3" Intensity ="16.6157" Positon="226.136 390.649" />
       <Point id="4" Intensity ="14.6039" Positon="178.317 329.439" />
       <Point id="5" Intensity ="12.8353" Positon="304.73 390.761" />
       <Point id="6" Intensity ="8.61961" Positon="299.583 234.166" />
       <Point id="7" Intensity ="6.87451" Positon="235.083 328.064" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_128">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="128" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.0902"
      SegmentationPoints="356.569 235.207 298.119 233.914 178.776 234.106 356.941 329.662 236.8 327.956 178.305 329.24" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.4" Positon="356.941 329.662" />
       <Point id="1" Intensity ="19.4588" Positon="178.776 234.106" />
       <Point id="2" Intensity ="16.9922" Positon="356.569 235.207" />
       <Point id="3" Intensity ="15.9882" Positon="226.071 390.735" />
       <Point id="4" Intensity ="13.349" Positon="178.305 329.24" />
       <Point id="5" Intensity ="12.3177" Positon="304.517 390.249" />
       <Point id="6" Intensity ="8.42353" Positon="298.119 233.914" />
       <Point id="7" Intensity ="7.46667" Positon="236.8 327.956" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_129">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="129" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.7059"
      SegmentationPoints="356.919 235.258 298.191 233.99 178.66 234.01 356.839 329.381 237.773 327.686 178.167 329.112" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.5451" Positon="356.839 329.381" />
       <Point id="1" Intensity ="18.7451" Positon="178.66 234.01" />
       <Point id="2" Intensity ="17.1725" Positon="356.919 235.258" />
       <Point id="3" Intensity ="15.9529" Positon="226.006 390.771" />
       <Point id="4" Intensity ="14.4627" Positon="178.167 329.112" />
       <Point id="5" Intensity ="13.4431" Positon="304.904 390.846" />
       <Point id="6" Intensity ="8.10589" Positon="237.773 327.686" />
       <Point id="7" Intensity ="5.67452" Positon="298.191 233.99" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_130">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="130" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="81.5765"
      SegmentationPoints="357.112 235.318 295.724 234 179.168 233.998 356.834 329.217 239.949 327.874 178.416 329.113" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.9177" Positon="356.834 329.217" />
       <Point id="1" Intensity ="18.7216" Positon="179.168 233.998" />
       <Point id="2" Intensity ="16.8745" Positon="357.112 235.318" />
       <Point id="3" Intensity ="15.1216" Positon="226.173 390.599" />
       <Point id="4" Intensity ="13.251" Positon="178.416 329.113" />
       <Point id="5" Intensity ="12.4079" Positon="304.472 390.124" />
       <Point id="6" Intensity ="8.63922" Positon="239.949 327.874" />
       <Point id="7" Intensity ="4.17255" Positon="295.724 234" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_131">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="131" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.3647"
      SegmentationPoints="357.248 235.398 293.265 233.837 179.354 233.622 356.874 329.499 241.956 327.692 178.252 329.009" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.8941" Positon="356.874 329.499" />
       <Point id="1" Intensity ="18.0118" Positon="179.354 233.622" />
       <Point id="2" Intensity ="17.4824" Positon="357.248 235.398" />
       <Point id="3" Intensity ="16.0784" Positon="226.136 390.669" />
       <Point id="4" Intensity ="13.9608" Positon="178.252 329.009" />
       <Point id="5" Intensity ="12.6745" Positon="304.782 390.423" />
       <Point id="6" Intensity ="9.47451" Positon="241.956 327.692" />
       <Point id="7" Intensity ="8.54118" Positon="293.265 233.837" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_132">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="132" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.1177"
      SegmentationPoints="356.604 234.573 291.346 233.54 179.585 233.227 356.927 328.897 245.106 326.912 178.101 328.927" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.7176" Positon="356.604 234.573" />
       <Point id="1" Intensity ="18.5882" Positon="179.585 233.227" />
       <Point id="2" Intensity ="18.2157" Positon="356.927 328.897" />
       <Point id="3" Intensity ="16.5922" Positon="225.966 390.811" />
       <Point id="4" Intensity ="15.298" Positon="178.101 328.927" />
       <Point id="5" Intensity ="12.9843" Positon="304.787 390.655" />
       <Point id="6" Intensity ="7.8549" Positon="291.346 233.54" />
       <Point id="7" Intensity ="7.44314" Positon="245.106 326.912" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_133">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="133" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.1059"
      SegmentationPoints="357.245 234.975 289.536 233.372 179.797 233.183 357.129 329.116 245.538 326.872 178.167 328.834" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.3451" Positon="357.129 329.116" />
       <Point id="1" Intensity ="18.0941" Positon="357.245 234.975" />
       <Point id="2" Intensity ="17.4235" Positon="179.797 233.183" />
       <Point id="3" Intensity ="15.9882" Positon="226.238 390.569" />
       <Point id="4" Intensity ="15.5216" Positon="178.167 328.834" />
       <Point id="5" Intensity ="12.9177" Positon="304.729 390.819" />
       <Point id="6" Intensity ="8.54509" Positon="289.536 233.372" />
       <Point id="7" Intensity ="6.17647" Positon="245.538 326.872" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_134">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="134" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="87.7294"
      SegmentationPoints="356.794 234.352 288.729 233.199 179.856 232.972 356.999 328.839 247.157 326.801 178.158 328.67" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.9059" Positon="356.794 234.352" />
       <Point id="1" Intensity ="18.7255" Positon="356.999 328.839" />
       <Point id="2" Intensity ="18.4235" Positon="179.856 232.972" />
       <Point id="3" Intensity ="15.4" Positon="178.158 328.67" />
       <Point id="4" Intensity ="15.2745" Positon="226.288 390.514" />
       <Point id="5" Intensity ="13.8745" Positon="304.759 390.879" />
       <Point id="6" Intensity ="8.80392" Positon="247.157 326.801" />
       <Point id="7" Intensity ="7.47058" Positon="288.729 233.199" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_135">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="135" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.5294"
      SegmentationPoints="357.001 234.364 286.426 232.881 180.273 232.663 357.262 328.808 248.592 326.795 177.972 328.744" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.5373" Positon="180.273 232.663" />
       <Point id="1" Intensity ="17.6941" Positon="357.001 234.364" />
       <Point id="2" Intensity ="17.4274" Positon="357.262 328.808" />
       <Point id="3" Intensity ="16.8745" Positon="225.935 390.78" />
       <Point id="4" Intensity ="13.9804" Positon="177.972 328.744" />
       <Point id="5" Intensity ="13.5451" Positon="305.017 391.029" />
       <Point id="6" Intensity ="9.65098" Positon="248.592 326.795" />
       <Point id="7" Intensity ="9.23922" Positon="286.426 232.881" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_136">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="136" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85.3255"
      SegmentationPoints="357.187 233.985 284.831 232.415 180.718 231.957 357.509 328.639 250.668 325.805 178.269 327.842" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.7216" Positon="357.509 328.639" />
       <Point id="1" Intensity ="19.6706" Positon="357.187 233.985" />
       <Point id="2" Intensity ="18.9255" Positon="180.718 231.957" />
       <Point id="3" Intensity ="16.3059" Positon="226.107 390.669" />
       <Point id="4" Intensity ="14" Positon="178.269 327.842" />
       <Point id="5" Intensity ="13.1333" Positon="304.803 390.795" />
       <Point id="6" Intensity ="6.66667" Positon="250.668 325.805" />
       <Point id="7" Intensity ="5.34118" Positon="284.831 232.415" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_137">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="137" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.2745"
      SegmentationPoints="357.796 233.723 283.737 231.736 181.512 231.353 357.649 328.291 252.428 325.798 178.894 327.442" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.9451" Positon="357.649 328.291" />
       <Point id="1" Intensity ="20.6824" Positon="357.796 233.723" />
       <Point id="2" Intensity ="16.3059" Positon="226.116 390.696" />
       <Point id="3" Intensity ="13.9216" Positon="181.512 231.353" />
       <Point id="4" Intensity ="13.7922" Positon="178.894 327.442" />
       <Point id="5" Intensity ="13.0314" Positon="304.665 390.402" />
       <Point id="6" Intensity ="9.04314" Positon="283.737 231.736" />
       <Point id="7" Intensity ="7.8902" Positon="252.428 325.798" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_138">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="138" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="92.1804"
      SegmentationPoints="357.628 233.21 283.237 231.63 180.433 231.399 357.625 327.665 252.808 325.399 179.214 326.669" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.349" Positon="357.628 233.21" />
       <Point id="1" Intensity ="20.4196" Positon="357.625 327.665" />
       <Point id="2" Intensity ="19.1137" Positon="180.433 231.399" />
       <Point id="3" Intensity ="17.3294" Positon="225.893 390.931" />
       <Point id="4" Intensity ="14.7882" Positon="179.214 326.669" />
       <Point id="5" Intensity ="13.5373" Positon="304.609 390.559" />
       <Point id="6" Intensity ="11.2941" Positon="283.237 231.63" />
       <Point id="7" Intensity ="5.21569" Positon="252.808 325.399" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_139">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="139" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.6"
      SegmentationPoints="357.346 232.907 282.449 231.39 180.087 231.138 357.504 327.532 254.698 324.858 179.021 326.048" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.1529" Positon="357.346 232.907" />
       <Point id="1" Intensity ="20.7608" Positon="357.504 327.532" />
       <Point id="2" Intensity ="19.6314" Positon="180.087 231.138" />
       <Point id="3" Intensity ="16.2118" Positon="226.168 390.576" />
       <Point id="4" Intensity ="14.6784" Positon="179.021 326.048" />
       <Point id="5" Intensity ="12.3961" Positon="304.686 390.408" />
       <Point id="6" Intensity ="9.09412" Positon="282.449 231.39" />
       <Point id="7" Intensity ="6.28235" Positon="254.698 324.858" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_140">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="140" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="85.4588"
      SegmentationPoints="356.836 232.697 279.386 231 180.107 231.35 357.294 327.169 256.993 325.389 178.417 326.631" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.6314" Positon="357.294 327.169" />
       <Point id="1" Intensity ="20.2745" Positon="180.107 231.35" />
       <Point id="2" Intensity ="17.9059" Positon="356.836 232.697" />
       <Point id="3" Intensity ="16.0745" Positon="226.224 390.554" />
       <Point id="4" Intensity ="14.102" Positon="178.417 326.631" />
       <Point id="5" Intensity ="12.6275" Positon="304.447 390.203" />
       <Point id="6" Intensity ="5.50588" Positon="256.993 325.389" />
       <Point id="7" Intensity ="5.03922" Positon="279.386 231" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_141">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="141" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="94.1804"
      SegmentationPoints="357.485 232.597 278.069 231.06 179.932 230.779 357.281 327.063 257.439 324.847 179.083 325.609" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.0784" Positon="357.281 327.063" />
       <Point id="1" Intensity ="21.4824" Positon="357.485 232.597" />
       <Point id="2" Intensity ="18.1569" Positon="179.932 230.779" />
       <Point id="3" Intensity ="16.1647" Positon="179.083 325.609" />
       <Point id="4" Intensity ="15.4471" Positon="226.541 390.227" />
       <Point id="5" Intensity ="13.6353" Positon="304.696 390.494" />
       <Point id="6" Intensity ="10.5412" Positon="278.069 231.06" />
       <Point id="7" Intensity ="4.75686" Positon="257.439 324.847" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_142">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="142" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="87.7059"
      SegmentationPoints="357.211 232.199 276.677 230.986 180.009 230.725 357.336 326.771 259.633 324.883 179.01 325.531" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.7294" Positon="357.211 232.199" />
       <Point id="1" Intensity ="19.4823" Positon="357.336 326.771" />
       <Point id="2" Intensity ="18.2" Positon="180.009 230.725" />
       <Point id="3" Intensity ="16.0274" Positon="226.115 390.631" />
       <Point id="4" Intensity ="15.9804" Positon="179.01 325.531" />
       <Point id="5" Intensity ="13.0627" Positon="304.294 390.129" />
       <Point id="6" Intensity ="8.16079" Positon="276.677 230.986" />
       <Point id="7" Intensity ="6.15294" Positon="259.633 324.883" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_143">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="143" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="83.7608"
      SegmentationPoints="357.198 231.97 274.673 231 181.033 230.342 357.818 326.81 262.051 324.893 179.017 325.283" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.0353" Positon="357.818 326.81" />
       <Point id="1" Intensity ="18.4628" Positon="357.198 231.97" />
       <Point id="2" Intensity ="16.5922" Positon="226.127 390.657" />
       <Point id="3" Intensity ="15.8392" Positon="181.033 230.342" />
       <Point id="4" Intensity ="13.8353" Positon="179.017 325.283" />
       <Point id="5" Intensity ="13.7451" Positon="304.673 390.635" />
       <Point id="6" Intensity ="11.1647" Positon="274.673 231" />
       <Point id="7" Intensity ="5.42353" Positon="262.051 324.893" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_144">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="144" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="93.0157"
      SegmentationPoints="357.475 231.932 272.872 230.763 180.545 230.19 357.757 326.643 263.681 324.8 178.585 325.099" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.0353" Positon="357.475 231.932" />
       <Point id="1" Intensity ="20.6706" Positon="357.757 326.643" />
       <Point id="2" Intensity ="19.0471" Positon="180.545 230.19" />
       <Point id="3" Intensity ="16.251" Positon="226.095 390.687" />
       <Point id="4" Intensity ="14.8118" Positon="178.585 325.099" />
       <Point id="5" Intensity ="12.7961" Positon="304.653 390.435" />
       <Point id="6" Intensity ="9.94118" Positon="272.872 230.763" />
       <Point id="7" Intensity ="7.50981" Positon="263.681 324.8" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_145">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="145" />
    <Output SegmentationSuccess="0" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.3569" Positon="357.517 231.788" />
       <Point id="1" Intensity ="22.1804" Positon="180.621 229.857" />
       <Point id="2" Intensity ="19.702" Positon="357.621 326.176" />
       <Point id="3" Intensity ="15.9961" Positon="178.455 324.905" />
       <Point id="4" Intensity ="15.6" Positon="225.978 390.731" />
       <Point id="5" Intensity ="13.8" Positon="304.876 390.859" />
       <Point id="6" Intensity ="5.53334" Positon="266.081 324.785" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_146">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="146" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="82.2157"
      SegmentationPoints="357.926 231.119 273.007 230 180.808 229.791 357.904 325.942 267.038 323.968 178.779 324.714" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.4392" Positon="180.808 229.791" />
       <Point id="1" Intensity ="18.749" Positon="357.904 325.942" />
       <Point id="2" Intensity ="17.7843" Positon="357.926 231.119" />
       <Point id="3" Intensity ="17.1216" Positon="225.902 390.987" />
       <Point id="4" Intensity ="15.8863" Positon="178.779 324.714" />
       <Point id="5" Intensity ="13.0118" Positon="304.851 390.559" />
       <Point id="6" Intensity ="4.46275" Positon="267.038 323.968" />
       <Point id="7" Intensity ="3.89412" Positon="273.007 230" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_147">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="147" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="93.6392"
      SegmentationPoints="358.158 231.053 269.485 230 181.082 229.122 357.841 325.713 268.607 323.821 178.526 324.53" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.1843" Positon="358.158 231.053" />
       <Point id="1" Intensity ="20.8902" Positon="181.082 229.122" />
       <Point id="2" Intensity ="20.4941" Positon="357.841 325.713" />
       <Point id="3" Intensity ="15.851" Positon="226.029 390.738" />
       <Point id="4" Intensity ="15.3961" Positon="178.526 324.53" />
       <Point id="5" Intensity ="12.6628" Positon="304.856 390.574" />
       <Point id="6" Intensity ="8.80393" Positon="268.607 323.821" />
       <Point id="7" Intensity ="5.87059" Positon="269.485 230" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_148">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="148" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.6"
      SegmentationPoints="357.761 231.224 268.093 230 181.138 229.094 357.694 325.881 269.419 323.722 178.534 324.374" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.5412" Positon="357.761 231.224" />
       <Point id="1" Intensity ="20.1255" Positon="181.138 229.094" />
       <Point id="2" Intensity ="19.5255" Positon="357.694 325.881" />
       <Point id="3" Intensity ="16.4039" Positon="226.263 390.6" />
       <Point id="4" Intensity ="16.3137" Positon="178.534 324.374" />
       <Point id="5" Intensity ="13.8549" Positon="304.582 390.536" />
       <Point id="6" Intensity ="8.09412" Positon="269.419 323.722" />
       <Point id="7" Intensity ="6" Positon="268.093 230" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_149">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="149" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.0667"
      SegmentationPoints="358.209 230.873 267.09 229 180.8 228.881 357.674 325.368 269.998 322.888 178.592 323.803" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="24.7843" Positon="180.8 228.881" />
       <Point id="1" Intensity ="22.8118" Positon="358.209 230.873" />
       <Point id="2" Intensity ="19.2745" Positon="357.674 325.368" />
       <Point id="3" Intensity ="16.0745" Positon="226.04 390.731" />
       <Point id="4" Intensity ="14.1255" Positon="178.592 323.803" />
       <Point id="5" Intensity ="12.9726" Positon="304.741 390.727" />
       <Point id="6" Intensity ="5.49412" Positon="269.998 322.888" />
       <Point id="7" Intensity ="1.57647" Positon="267.09 229" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_150">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="150" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="99.4118"
      SegmentationPoints="357.849 230.633 265.697 229 180.719 228.731 357.429 325.179 271.19 322.893 178.325 323.759" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="24.8549" Positon="357.849 230.633" />
       <Point id="1" Intensity ="23.9804" Positon="180.719 228.731" />
       <Point id="2" Intensity ="19.6118" Positon="357.429 325.179" />
       <Point id="3" Intensity ="17.4157" Positon="178.325 323.759" />
       <Point id="4" Intensity ="16.7922" Positon="226.091 390.687" />
       <Point id="5" Intensity ="13.2157" Positon="304.699 390.503" />
       <Point id="6" Intensity ="7.0902" Positon="271.19 322.893" />
       <Point id="7" Intensity ="6.45883" Positon="265.697 229" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_151">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="151" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="99.6353"
      SegmentationPoints="358.035 230.579 265.233 229 180.383 228.819 357.41 324.862 272.532 322.862 178.201 323.726" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.7333" Positon="358.035 230.579" />
       <Point id="1" Intensity ="22.3647" Positon="180.383 228.819" />
       <Point id="2" Intensity ="18.1059" Positon="178.201 323.726" />
       <Point id="3" Intensity ="17.8039" Positon="357.41 324.862" />
       <Point id="4" Intensity ="15.6039" Positon="226.395 390.322" />
       <Point id="5" Intensity ="12.5686" Positon="304.748 390.487" />
       <Point id="6" Intensity ="9.40392" Positon="265.233 229" />
       <Point id="7" Intensity ="8.22353" Positon="272.532 322.862" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_152">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="152" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="94.9412"
      SegmentationPoints="357.52 230.094 264.166 229 179.771 228.526 357.073 324.414 273.449 322.377 177.863 323.301" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="24.6588" Positon="357.52 230.094" />
       <Point id="1" Intensity ="21.5804" Positon="179.771 228.526" />
       <Point id="2" Intensity ="19.1608" Positon="357.073 324.414" />
       <Point id="3" Intensity ="15.6314" Positon="226.014 390.825" />
       <Point id="4" Intensity ="14.6941" Positon="177.863 323.301" />
       <Point id="5" Intensity ="12.1726" Positon="304.521 390.163" />
       <Point id="6" Intensity ="10.2706" Positon="264.166 229" />
       <Point id="7" Intensity ="4.57647" Positon="273.449 322.377" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_153">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="153" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="97.7922"
      SegmentationPoints="357.331 229.743 263.124 228 179.854 227.872 356.508 323.902 275.147 321.751 177.406 322.905" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="26.0588" Positon="357.331 229.743" />
       <Point id="1" Intensity ="20.7333" Positon="179.854 227.872" />
       <Point id="2" Intensity ="20.6235" Positon="356.508 323.902" />
       <Point id="3" Intensity ="15.2471" Positon="226.2 390.6" />
       <Point id="4" Intensity ="14.9608" Positon="177.406 322.905" />
       <Point id="5" Intensity ="12.1294" Positon="304.729 390.517" />
       <Point id="6" Intensity ="8.32549" Positon="275.147 321.751" />
       <Point id="7" Intensity ="7.0902" Positon="263.124 228" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_154">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="154" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="109.286"
      SegmentationPoints="357.094 229.581 260.636 228 179.426 227.527 356.44 323.829 275.3 321.769 177.137 321.572" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="26.4549" Positon="357.094 229.581" />
       <Point id="1" Intensity ="22.6784" Positon="179.426 227.527" />
       <Point id="2" Intensity ="21.1647" Positon="356.44 323.829" />
       <Point id="3" Intensity ="18.3725" Positon="177.137 321.572" />
       <Point id="4" Intensity ="15.851" Positon="226.246 390.507" />
       <Point id="5" Intensity ="13.9412" Positon="304.668 391.124" />
       <Point id="6" Intensity ="10.5137" Positon="260.636 228" />
       <Point id="7" Intensity ="10.102" Positon="275.3 321.769" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_155">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="155" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="102.31"
      SegmentationPoints="355.648 227.804 256.149 226 176.587 226.474 354.906 321.819 275.612 319.727 175.167 321.022" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="24.9294" Positon="355.648 227.804" />
       <Point id="1" Intensity ="20.5216" Positon="354.906 321.819" />
       <Point id="2" Intensity ="20.3451" Positon="176.587 226.474" />
       <Point id="3" Intensity ="17.4941" Positon="175.167 321.022" />
       <Point id="4" Intensity ="16.2784" Positon="225.979 390.82" />
       <Point id="5" Intensity ="12.1686" Positon="256.149 226" />
       <Point id="6" Intensity ="11.8628" Positon="304.555 390.263" />
       <Point id="7" Intensity ="6.85098" Positon="275.612 319.727" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_156">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="156" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.6824"
      SegmentationPoints="355.501 227.794 255.712 225.988 177.449 225.534 354.261 321.4 276.979 319.429 175.2 320.344" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.7922" Positon="355.501 227.794" />
       <Point id="1" Intensity ="20.0549" Positon="177.449 225.534" />
       <Point id="2" Intensity ="19.5137" Positon="354.261 321.4" />
       <Point id="3" Intensity ="16.1882" Positon="226.034 390.724" />
       <Point id="4" Intensity ="15.1294" Positon="175.2 320.344" />
       <Point id="5" Intensity ="12.4667" Positon="304.672 390.36" />
       <Point id="6" Intensity ="7.8" Positon="255.712 225.988" />
       <Point id="7" Intensity ="5.39216" Positon="276.979 319.429" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_157">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="157" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="93.5137"
      SegmentationPoints="354.466 227.305 251.735 225 175.576 226.228 353.34 321.098 278.449 319.593 174.097 320.89" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.4" Positon="354.466 227.305" />
       <Point id="1" Intensity ="20.6706" Positon="353.34 321.098" />
       <Point id="2" Intensity ="19.1569" Positon="175.576 226.228" />
       <Point id="3" Intensity ="17.5882" Positon="174.097 320.89" />
       <Point id="4" Intensity ="16.7255" Positon="226.268 390.582" />
       <Point id="5" Intensity ="12.8824" Positon="304.754 390.538" />
       <Point id="6" Intensity ="8.38824" Positon="278.449 319.593" />
       <Point id="7" Intensity ="5.3098" Positon="251.735 225" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_158">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="158" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.6471"
      SegmentationPoints="354.111 226.75 250.709 224.967 175.845 225.863 353.412 320.961 278.184 318.94 174.61 320.095" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.9882" Positon="353.412 320.961" />
       <Point id="1" Intensity ="22.7137" Positon="175.845 225.863" />
       <Point id="2" Intensity ="20.0314" Positon="354.111 226.75" />
       <Point id="3" Intensity ="15.6471" Positon="226.216 390.56" />
       <Point id="4" Intensity ="13.8039" Positon="174.61 320.095" />
       <Point id="5" Intensity ="13.0471" Positon="304.69 390.676" />
       <Point id="6" Intensity ="6.80785" Positon="278.184 318.94" />
       <Point id="7" Intensity ="3.30196" Positon="250.709 224.967" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_159">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="159" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.1294"
      SegmentationPoints="354.171 226.828 247.353 225.314 175.708 226.041 353.354 320.908 280.003 318.917 174.215 320.595" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.4823" Positon="353.354 320.908" />
       <Point id="1" Intensity ="21.3333" Positon="175.708 226.041" />
       <Point id="2" Intensity ="21.2236" Positon="354.171 226.828" />
       <Point id="3" Intensity ="15.5922" Positon="226.064 390.675" />
       <Point id="4" Intensity ="13.6314" Positon="174.215 320.595" />
       <Point id="5" Intensity ="13.353" Positon="304.842 390.754" />
       <Point id="6" Intensity ="6.21961" Positon="280.003 318.917" />
       <Point id="7" Intensity ="3.23922" Positon="247.353 225.314" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_160">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="160" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="93.3334"
      SegmentationPoints="353.587 226.289 248.308 224.307 175.859 225.513 353.575 320.558 281.037 318.825 174.575 319.524" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.1412" Positon="353.587 226.289" />
       <Point id="1" Intensity ="20.8353" Positon="175.859 225.513" />
       <Point id="2" Intensity ="19.7647" Positon="353.575 320.558" />
       <Point id="3" Intensity ="16.8039" Positon="174.575 319.524" />
       <Point id="4" Intensity ="15.6667" Positon="226.071 390.66" />
       <Point id="5" Intensity ="12.7373" Positon="304.837 390.507" />
       <Point id="6" Intensity ="9.01961" Positon="281.037 318.825" />
       <Point id="7" Intensity ="5.76863" Positon="248.308 224.307" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_161">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="161" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="87.9255"
      SegmentationPoints="352.86 225.578 245.554 224.526 175.635 225.26 353.578 320.443 283.194 318.468 174.369 319.375" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.0039" Positon="353.578 320.443" />
       <Point id="1" Intensity ="18.5059" Positon="352.86 225.578" />
       <Point id="2" Intensity ="17.8157" Positon="175.635 225.26" />
       <Point id="3" Intensity ="16.2392" Positon="225.997 390.658" />
       <Point id="4" Intensity ="15.5961" Positon="174.369 319.375" />
       <Point id="5" Intensity ="12.6039" Positon="304.935 390.557" />
       <Point id="6" Intensity ="9.37255" Positon="245.554 224.526" />
       <Point id="7" Intensity ="6.63137" Positon="283.194 318.468" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_162">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="162" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="94.1255"
      SegmentationPoints="352.306 224.923 243.803 223.898 175.385 224.847 353.333 319.925 285.144 317.95 173.751 319.066" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.9529" Positon="353.333 319.925" />
       <Point id="1" Intensity ="19.8039" Positon="352.306 224.923" />
       <Point id="2" Intensity ="18.5137" Positon="175.385 224.847" />
       <Point id="3" Intensity ="17.149" Positon="173.751 319.066" />
       <Point id="4" Intensity ="16.7255" Positon="226.085 390.68" />
       <Point id="5" Intensity ="12.8432" Positon="304.712 390.524" />
       <Point id="6" Intensity ="8.90196" Positon="243.803 223.898" />
       <Point id="7" Intensity ="8.80392" Positon="285.144 317.95" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_163">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="163" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="95.6236"
      SegmentationPoints="352.376 224.806 244.234 223.779 175.823 224.574 353.335 319.634 285.525 317.897 173.897 318.869" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.2745" Positon="352.376 224.806" />
       <Point id="1" Intensity ="20.0314" Positon="353.335 319.634" />
       <Point id="2" Intensity ="18.6157" Positon="175.823 224.574" />
       <Point id="3" Intensity ="16.5216" Positon="173.897 318.869" />
       <Point id="4" Intensity ="15.1412" Positon="226.29 390.537" />
       <Point id="5" Intensity ="12.8078" Positon="304.906 390.916" />
       <Point id="6" Intensity ="9.81961" Positon="285.525 317.897" />
       <Point id="7" Intensity ="9.36079" Positon="244.234 223.779" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_164">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="164" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.7451"
      SegmentationPoints="352.287 224.814 244.258 223.504 175.69 224.236 353.226 319.805 286.127 318.04 173.37 318.805" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.8471" Positon="352.287 224.814" />
       <Point id="1" Intensity ="20.1725" Positon="353.226 319.805" />
       <Point id="2" Intensity ="17.6196" Positon="173.37 318.805" />
       <Point id="3" Intensity ="17.0549" Positon="175.69 224.236" />
       <Point id="4" Intensity ="15.1098" Positon="226.128 390.662" />
       <Point id="5" Intensity ="13.1765" Positon="304.689 390.381" />
       <Point id="6" Intensity ="10.6627" Positon="286.127 318.04" />
       <Point id="7" Intensity ="5.38824" Positon="244.258 223.504" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_165">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="165" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.9059"
      SegmentationPoints="351.838 224.519 243.032 223.586 175.203 224.684 352.855 319.702 286.774 317.958 173.179 319.215" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.4941" Positon="351.838 224.519" />
       <Point id="1" Intensity ="19.2353" Positon="352.855 319.702" />
       <Point id="2" Intensity ="17.1765" Positon="175.203 224.684" />
       <Point id="3" Intensity ="16.8824" Positon="173.179 319.215" />
       <Point id="4" Intensity ="15.9922" Positon="226.092 390.684" />
       <Point id="5" Intensity ="12.2275" Positon="304.689 390.424" />
       <Point id="6" Intensity ="11.1333" Positon="286.774 317.958" />
       <Point id="7" Intensity ="4.98432" Positon="243.032 223.586" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_166">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="166" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="92.451"
      SegmentationPoints="351.484 224.241 239.096 223.605 175.389 223.971 352.527 319.291 288.518 317.375 172.628 318.71" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.8078" Positon="351.484 224.241" />
       <Point id="1" Intensity ="18.1294" Positon="352.527 319.291" />
       <Point id="2" Intensity ="16.6824" Positon="175.389 223.971" />
       <Point id="3" Intensity ="16.4039" Positon="226.155 390.68" />
       <Point id="4" Intensity ="15.1255" Positon="172.628 318.71" />
       <Point id="5" Intensity ="12.9137" Positon="304.781 390.444" />
       <Point id="6" Intensity ="10.1373" Positon="239.096 223.605" />
       <Point id="7" Intensity ="9.56863" Positon="288.518 317.375" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_167">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="167" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="88.7412"
      SegmentationPoints="351.033 224.094 238.18 223 174.84 224.018 352.075 319.05 289.824 317.447 172.431 318.536" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.7098" Positon="351.033 224.094" />
       <Point id="1" Intensity ="18.6941" Positon="172.431 318.536" />
       <Point id="2" Intensity ="18.102" Positon="174.84 224.018" />
       <Point id="3" Intensity ="18.0902" Positon="352.075 319.05" />
       <Point id="4" Intensity ="16.7098" Positon="226.2 390.646" />
       <Point id="5" Intensity ="13.3255" Positon="304.586 390.409" />
       <Point id="6" Intensity ="9.40785" Positon="289.824 317.447" />
       <Point id="7" Intensity ="2.73726" Positon="238.18 223" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_168">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="168" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="92.9765"
      SegmentationPoints="350.915 224.096 236.432 223.15 174.485 223.942 351.987 319.001 290.857 317.221 172.199 318.418" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.2628" Positon="350.915 224.096" />
       <Point id="1" Intensity ="19.5333" Positon="174.485 223.942" />
       <Point id="2" Intensity ="18.5529" Positon="351.987 319.001" />
       <Point id="3" Intensity ="17.1529" Positon="172.199 318.418" />
       <Point id="4" Intensity ="15.7686" Positon="226.144 390.797" />
       <Point id="5" Intensity ="13.9647" Positon="304.783 390.899" />
       <Point id="6" Intensity ="9.23138" Positon="290.857 317.221" />
       <Point id="7" Intensity ="6.24314" Positon="236.432 223.15" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_169">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="169" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.9608"
      SegmentationPoints="350.711 223.977 235.508 223.197 174.398 223.868 351.956 318.984 291.891 317.178 171.561 318.733" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.8079" Positon="350.711 223.977" />
       <Point id="1" Intensity ="18.251" Positon="351.956 318.984" />
       <Point id="2" Intensity ="18.0941" Positon="174.398 223.868" />
       <Point id="3" Intensity ="16.1255" Positon="226.212 390.587" />
       <Point id="4" Intensity ="14.6235" Positon="171.561 318.733" />
       <Point id="5" Intensity ="13.2902" Positon="304.624 390.442" />
       <Point id="6" Intensity ="9.92941" Positon="291.891 317.178" />
       <Point id="7" Intensity ="7.25491" Positon="235.508 223.197" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_170">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="170" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="83.3961"
      SegmentationPoints="350.411 223.499 232.936 222.744 174.632 223.501 351.381 318.099 293.187 316.68 171.399 318.701" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.8078" Positon="350.411 223.499" />
       <Point id="1" Intensity ="17.7961" Positon="351.381 318.099" />
       <Point id="2" Intensity ="16.1529" Positon="171.399 318.701" />
       <Point id="3" Intensity ="15.6431" Positon="226.225 390.582" />
       <Point id="4" Intensity ="13.3686" Positon="174.632 223.501" />
       <Point id="5" Intensity ="12.0471" Positon="304.931 390.719" />
       <Point id="6" Intensity ="10.0863" Positon="293.187 316.68" />
       <Point id="7" Intensity ="6.18432" Positon="232.936 222.744" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_171">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="171" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.8549"
      SegmentationPoints="350.369 223.688 230.996 223.141 173.739 223.795 351.132 318.191 293.451 316.739 171.416 318.481" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.4196" Positon="350.369 223.688" />
       <Point id="1" Intensity ="17.9608" Positon="173.739 223.795" />
       <Point id="2" Intensity ="17.5882" Positon="171.416 318.481" />
       <Point id="3" Intensity ="16.9608" Positon="351.132 318.191" />
       <Point id="4" Intensity ="15.9647" Positon="226.121 390.739" />
       <Point id="5" Intensity ="13.8039" Positon="304.868 390.895" />
       <Point id="6" Intensity ="10.4863" Positon="293.451 316.739" />
       <Point id="7" Intensity ="5.43922" Positon="230.996 223.141" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_172">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="172" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.4392"
      SegmentationPoints="350.013 223.295 229.631 222.729 173.86 223.31 351.223 318.077 295.582 316.717 171.179 317.849" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.4274" Positon="350.013 223.295" />
       <Point id="1" Intensity ="18.8157" Positon="173.86 223.31" />
       <Point id="2" Intensity ="16.6314" Positon="226.024 390.923" />
       <Point id="3" Intensity ="16.4549" Positon="351.223 318.077" />
       <Point id="4" Intensity ="15.5686" Positon="171.179 317.849" />
       <Point id="5" Intensity ="13.7059" Positon="304.822 390.817" />
       <Point id="6" Intensity ="9.8" Positon="295.582 316.717" />
       <Point id="7" Intensity ="6.37255" Positon="229.631 222.729" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_173">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="173" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.8981"
      SegmentationPoints="349.725 222.89 229.433 222.633 173.887 223.367 350.261 317.24 296.174 316.507 171.568 317.772" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.7883" Positon="349.725 222.89" />
       <Point id="1" Intensity ="19.4392" Positon="173.887 223.367" />
       <Point id="2" Intensity ="17.098" Positon="171.568 317.772" />
       <Point id="3" Intensity ="16.3882" Positon="226.073 390.74" />
       <Point id="4" Intensity ="15.7726" Positon="350.261 317.24" />
       <Point id="5" Intensity ="12.5961" Positon="304.894 390.881" />
       <Point id="6" Intensity ="11.9686" Positon="296.174 316.507" />
       <Point id="7" Intensity ="5.83137" Positon="229.433 222.633" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_174">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="174" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.6392"
      SegmentationPoints="351.227 223.778 229.336 222.848 175.264 223.189 352.204 318.693 298.592 317.248 172.218 317.686" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.0745" Positon="351.227 223.778" />
       <Point id="1" Intensity ="18.6784" Positon="175.264 223.189" />
       <Point id="2" Intensity ="18.3176" Positon="352.204 318.693" />
       <Point id="3" Intensity ="17.7843" Positon="172.218 317.686" />
       <Point id="4" Intensity ="17.2981" Positon="226.085 390.822" />
       <Point id="5" Intensity ="13.7961" Positon="304.879 390.928" />
       <Point id="6" Intensity ="11.5569" Positon="298.592 317.248" />
       <Point id="7" Intensity ="5.22745" Positon="229.336 222.848" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_175">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="175" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.1059"
      SegmentationPoints="349.526 222.773 227.658 222.519 174.351 223.148 350.994 317.457 299.722 316.665 171.689 317.495" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="19.8706" Positon="174.351 223.148" />
       <Point id="1" Intensity ="19.4196" Positon="349.526 222.773" />
       <Point id="2" Intensity ="17.7216" Positon="350.994 317.457" />
       <Point id="3" Intensity ="17.0588" Positon="226.185 390.657" />
       <Point id="4" Intensity ="15.5961" Positon="171.689 317.495" />
       <Point id="5" Intensity ="13.4784" Positon="304.692 390.87" />
       <Point id="6" Intensity ="11.2" Positon="299.722 316.665" />
       <Point id="7" Intensity ="7.29804" Positon="227.658 222.519" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_176">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="176" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.6431"
      SegmentationPoints="350.336 223.277 226.392 222.586 174.578 223.158 352.054 318.431 301.304 317.116 171.778 317.468" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.851" Positon="350.336 223.277" />
       <Point id="1" Intensity ="18.8314" Positon="174.578 223.158" />
       <Point id="2" Intensity ="18.7922" Positon="352.054 318.431" />
       <Point id="3" Intensity ="15.498" Positon="225.941 390.772" />
       <Point id="4" Intensity ="14.7177" Positon="171.778 317.468" />
       <Point id="5" Intensity ="12.5765" Positon="304.743 390.432" />
       <Point id="6" Intensity ="10.0706" Positon="301.304 317.116" />
       <Point id="7" Intensity ="6.38039" Positon="226.392 222.586" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_177">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="177" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.0784"
      SegmentationPoints="348.994 222.206 224.811 221.444 173.557 222.156 349.788 316.428 300.842 315.713 170.165 317.013" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.5569" Positon="348.994 222.206" />
       <Point id="1" Intensity ="18.7098" Positon="173.557 222.156" />
       <Point id="2" Intensity ="16.5216" Positon="226.267 390.553" />
       <Point id="3" Intensity ="15.2902" Positon="349.788 316.428" />
       <Point id="4" Intensity ="14.098" Positon="170.165 317.013" />
       <Point id="5" Intensity ="12.9608" Positon="304.664 390.84" />
       <Point id="6" Intensity ="9.42745" Positon="300.842 315.713" />
       <Point id="7" Intensity ="3.99608" Positon="224.811 221.444" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_178">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="178" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.1922"
      SegmentationPoints="349.744 221.686 222.692 220.8 172.08 222.029 350.339 316.168 302.254 315.217 169.209 316.939" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.8157" Positon="172.08 222.029" />
       <Point id="1" Intensity ="18.9059" Positon="169.209 316.939" />
       <Point id="2" Intensity ="16.1412" Positon="350.339 316.168" />
       <Point id="3" Intensity ="16.1177" Positon="225.723 391.103" />
       <Point id="4" Intensity ="14.251" Positon="349.744 221.686" />
       <Point id="5" Intensity ="11.9177" Positon="304.632 390.32" />
       <Point id="6" Intensity ="7.20392" Positon="302.254 315.217" />
       <Point id="7" Intensity ="5.87451" Positon="222.692 220.8" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_179">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="179" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="35.6588"
      SegmentationPoints="349.111 221.83 223.264 220.846 175.773 221.252 349.691 316.317 303.233 315.367 171.74 315.986" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="15.6118" Positon="225.97 390.952" />
       <Point id="1" Intensity ="13.3843" Positon="304.594 390.645" />
       <Point id="2" Intensity ="11.7098" Positon="349.691 316.317" />
       <Point id="3" Intensity ="8.47451" Positon="303.233 315.367" />
       <Point id="4" Intensity ="7.45491" Positon="349.111 221.83" />
       <Point id="5" Intensity ="6.33726" Positon="264.21 335.683" />
       <Point id="6" Intensity ="3.66667" Positon="171.74 315.986" />
       <Point id="7" Intensity ="3.07843" Positon="144.332 341.61" />
       <Point id="8" Intensity ="2.21177" Positon="175.773 221.252" />
       <Point id="9" Intensity ="2.14902" Positon="298.392 334.79" />
       <Point id="10" Intensity ="2.14118" Positon="223.264 220.846" />
       <Point id="11" Intensity ="1.53726" Positon="261.505 294.796" />
       <Point id="12" Intensity ="1.50196" Positon="231.225 333.003" />
       <Point id="13" Intensity ="1.02353" Positon="184 341" />
       <Point id="14" Intensity ="0.772549" Positon="174.426 334.147" />
       <Point id="15" Intensity ="0.768627" Positon="121.367 337.837" />
       <Point id="16" Intensity ="0.678431" Positon="170.584 342" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_180">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="180" />
    <Output SegmentationSuccess="0" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="16.6392" Positon="226.215 390.615" />
       <Point id="1" Intensity ="14.1451" Positon="304.785 390.831" />
       <Point id="2" Intensity ="9.48628" Positon="96.0694 335.47" />
       <Point id="3" Intensity ="7.77255" Positon="303.932 316.268" />
       <Point id="4" Intensity ="6.41177" Positon="264.016 334.614" />
       <Point id="5" Intensity ="4.46275" Positon="144.142 336.749" />
       <Point id="6" Intensity ="4.42354" Positon="400.279 338.673" />
       <Point id="7" Intensity ="4.27059" Positon="431.884 336.219" />
       <Point id="8" Intensity ="3.50196" Positon="349.702 316.235" />
       <Point id="9" Intensity ="3.41176" Positon="348.777 221.431" />
       <Point id="10" Intensity ="2.67451" Positon="165.447 337.041" />
       <Point id="11" Intensity ="2.43922" Positon="298.903 335.963" />
       <Point id="12" Intensity ="1.99608" Positon="184.697 339.297" />
       <Point id="13" Intensity ="1.98432" Positon="373.933 340.563" />
       <Point id="14" Intensity ="1.83137" Positon="123.786 337.325" />
       <Point id="15" Intensity ="1.72157" Positon="183.936 325.426" />
       <Point id="16" Intensity ="1.66275" Positon="263.127 295" />
       <Point id="17" Intensity ="1.27059" Positon="214.049 348.697" />
       <Point id="18" Intensity ="1.04706" Positon="357.416 336.052" />
       <Point id="19" Intensity ="1.00784" Positon="215.444 337.556" />
       <Point id="20" Intensity ="0.882353" Positon="82.6934 335" />
       <Point id="21" Intensity ="0.831373" Positon="386.962 341.132" />
       <Point id="22" Intensity ="0.74902" Positon="267.246 374.539" />
       <Point id="23" Intensity ="0.721569" Positon="287.685 331.658" />
       <Point id="24" Intensity ="0.717647" Positon="209.705 324.344" />
       <Point id="25" Intensity ="0.596078" Positon="197.276 335.276" />
       <Point id="26" Intensity ="0.568627" Positon="276 326" />
       <Point id="27" Intensity ="0.568627" Positon="208 334" />
       <Point id="28" Intensity ="0.568627" Positon="238 337" />
       <Point id="29" Intensity ="0.564706" Positon="229.083 331.813" />
       <Point id="30" Intensity ="0.454902" Positon="109 343" />
       <Point id="31" Intensity ="0.423529" Positon="338 338.5" />
       <Point id="32" Intensity ="0.341176" Positon="304 344" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_181">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="181" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="80.7726"
      SegmentationPoints="347.605 220.874 221.061 221.395 173.192 222.126 349.146 315.851 300.755 314.919 170.046 316.84" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.251" Positon="347.605 220.874" />
       <Point id="1" Intensity ="16.9726" Positon="349.146 315.851" />
       <Point id="2" Intensity ="16.3883" Positon="225.988 390.72" />
       <Point id="3" Intensity ="14.749" Positon="173.192 222.126" />
       <Point id="4" Intensity ="14.4706" Positon="170.046 316.84" />
       <Point id="5" Intensity ="13.1412" Positon="304.699 390.5" />
       <Point id="6" Intensity ="9.9098" Positon="300.755 314.919" />
       <Point id="7" Intensity ="6.41961" Positon="221.061 221.395" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_182">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="182" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="81.902"
      SegmentationPoints="348.132 221.71 223.52 221.785 172.722 222.145 349.37 316.068 299.721 315.694 169.872 317.01" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.7294" Positon="348.132 221.71" />
       <Point id="1" Intensity ="18.1569" Positon="349.37 316.068" />
       <Point id="2" Intensity ="17.1059" Positon="226.115 390.652" />
       <Point id="3" Intensity ="14.9765" Positon="172.722 222.145" />
       <Point id="4" Intensity ="13.4039" Positon="304.867 390.788" />
       <Point id="5" Intensity ="11.4588" Positon="169.872 317.01" />
       <Point id="6" Intensity ="10.6902" Positon="299.721 315.694" />
       <Point id="7" Intensity ="5.8902" Positon="223.52 221.785" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_183">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="183" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.4785"
      SegmentationPoints="348.199 221.68 226.793 221.717 173.038 222.341 349.828 316.263 298.165 315.599 170.291 317.089" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.3098" Positon="348.199 221.68" />
       <Point id="1" Intensity ="18.1177" Positon="173.038 222.341" />
       <Point id="2" Intensity ="17.1922" Positon="349.828 316.263" />
       <Point id="3" Intensity ="16.451" Positon="226.057 390.68" />
       <Point id="4" Intensity ="13.2628" Positon="304.96 390.817" />
       <Point id="5" Intensity ="12.3373" Positon="170.291 317.089" />
       <Point id="6" Intensity ="9.8549" Positon="298.165 315.599" />
       <Point id="7" Intensity ="7.66667" Positon="226.793 221.717" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_184">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="184" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="87.6863"
      SegmentationPoints="349.634 222.598 229.664 222.002 173.861 222.445 350.339 316.904 295.552 316.028 171.41 317.077" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.9804" Positon="349.634 222.598" />
       <Point id="1" Intensity ="17.098" Positon="350.339 316.904" />
       <Point id="2" Intensity ="16.2549" Positon="226.293 390.48" />
       <Point id="3" Intensity ="15.8314" Positon="173.861 222.445" />
       <Point id="4" Intensity ="14.0745" Positon="304.529 390.41" />
       <Point id="5" Intensity ="13.0667" Positon="171.41 317.077" />
       <Point id="6" Intensity ="12.0314" Positon="295.552 316.028" />
       <Point id="7" Intensity ="8.67844" Positon="229.664 222.002" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_185">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="185" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="84.5569"
      SegmentationPoints="349.975 222.961 229.801 222.528 173.955 222.921 350.841 317.464 294.418 316.32 171.424 317.792" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.2745" Positon="349.975 222.961" />
       <Point id="1" Intensity ="17.9686" Positon="173.955 222.921" />
       <Point id="2" Intensity ="17.4392" Positon="350.841 317.464" />
       <Point id="3" Intensity ="17.0706" Positon="225.779 391.067" />
       <Point id="4" Intensity ="14.5922" Positon="171.424 317.792" />
       <Point id="5" Intensity ="13.4628" Positon="304.619 390.757" />
       <Point id="6" Intensity ="9.08235" Positon="294.418 316.32" />
       <Point id="7" Intensity ="5.2" Positon="229.801 222.528" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_186">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="186" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="86.6667"
      SegmentationPoints="350.303 223.148 232.354 222.737 173.971 223.511 351.016 317.562 292.922 316.547 171.843 318.012" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.2431" Positon="350.303 223.148" />
       <Point id="1" Intensity ="18.3608" Positon="173.971 223.511" />
       <Point id="2" Intensity ="17.3922" Positon="351.016 317.562" />
       <Point id="3" Intensity ="17" Positon="171.843 318.012" />
       <Point id="4" Intensity ="16.2157" Positon="226.15 390.688" />
       <Point id="5" Intensity ="14.1098" Positon="304.621 390.717" />
       <Point id="6" Intensity ="9.19607" Positon="292.922 316.547" />
       <Point id="7" Intensity ="4.47451" Positon="232.354 222.737" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_187">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="187" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="87.9138"
      SegmentationPoints="350.45 223.503 235.686 223.035 174.398 223.876 351.724 318.436 291.854 317.026 172.125 318.379" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="18.9686" Positon="350.45 223.503" />
       <Point id="1" Intensity ="18.1882" Positon="174.398 223.876" />
       <Point id="2" Intensity ="17.4039" Positon="351.724 318.436" />
       <Point id="3" Intensity ="15.8627" Positon="225.768 390.809" />
       <Point id="4" Intensity ="15.2471" Positon="172.125 318.379" />
       <Point id="5" Intensity ="12.3255" Positon="304.596 390.517" />
       <Point id="6" Intensity ="10.6196" Positon="291.854 317.026" />
       <Point id="7" Intensity ="7.48628" Positon="235.686 223.035" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_188">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="188" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="92.9059"
      SegmentationPoints="351.143 224.106 237.315 223.411 174.948 223.97 352.046 318.929 290.098 317.421 172.375 318.657" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.3333" Positon="351.143 224.106" />
       <Point id="1" Intensity ="18.8784" Positon="174.948 223.97" />
       <Point id="2" Intensity ="18.4392" Positon="172.375 318.657" />
       <Point id="3" Intensity ="18.4157" Positon="352.046 318.929" />
       <Point id="4" Intensity ="16.2196" Positon="226.035 390.633" />
       <Point id="5" Intensity ="13.0824" Positon="304.846 390.564" />
       <Point id="6" Intensity ="9.57647" Positon="290.098 317.421" />
       <Point id="7" Intensity ="5.26275" Positon="237.315 223.411" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_189">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="189" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.1608"
      SegmentationPoints="351.377 224.265 238.665 223.67 175.43 223.955 352.494 319.161 289.059 317.512 172.65 318.792" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.9059" Positon="351.377 224.265" />
       <Point id="1" Intensity ="18.2627" Positon="352.494 319.161" />
       <Point id="2" Intensity ="16.4432" Positon="226.207 390.531" />
       <Point id="3" Intensity ="16.0549" Positon="172.65 318.792" />
       <Point id="4" Intensity ="16.0157" Positon="175.43 223.955" />
       <Point id="5" Intensity ="13.0431" Positon="304.956 390.759" />
       <Point id="6" Intensity ="9.77647" Positon="238.665 223.67" />
       <Point id="7" Intensity ="9.1451" Positon="289.059 317.512" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_190">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="190" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.5608"
      SegmentationPoints="351.758 224.447 241.13 223.455 175.471 224.242 352.951 319.601 287.562 317.788 172.993 319.145" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.5529" Positon="351.758 224.447" />
       <Point id="1" Intensity ="19.5647" Positon="352.951 319.601" />
       <Point id="2" Intensity ="17.3686" Positon="172.993 319.145" />
       <Point id="3" Intensity ="16.4784" Positon="175.471 224.242" />
       <Point id="4" Intensity ="15.2314" Positon="226.193 390.644" />
       <Point id="5" Intensity ="12.6079" Positon="304.728 390.398" />
       <Point id="6" Intensity ="9.4902" Positon="287.562 317.788" />
       <Point id="7" Intensity ="6.10588" Positon="241.13 223.455" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_191">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="191" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.1765"
      SegmentationPoints="351.731 224.7 242.359 223.719 175.267 224.548 353.082 319.867 286.911 318.161 173.383 318.92" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.0706" Positon="351.731 224.7" />
       <Point id="1" Intensity ="19.3569" Positon="353.082 319.867" />
       <Point id="2" Intensity ="17.4628" Positon="175.267 224.548" />
       <Point id="3" Intensity ="17.4196" Positon="173.383 318.92" />
       <Point id="4" Intensity ="15.6667" Positon="226.066 390.676" />
       <Point id="5" Intensity ="12.7765" Positon="304.888 390.805" />
       <Point id="6" Intensity ="9.59216" Positon="286.911 318.161" />
       <Point id="7" Intensity ="6.27451" Positon="242.359 223.719" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_192">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="192" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="89.0353"
      SegmentationPoints="352.232 225.062 243.604 224.003 175.421 224.833 353.377 320.129 284.71 318.228 173.682 319.116" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.0314" Positon="353.377 320.129" />
       <Point id="1" Intensity ="19.6667" Positon="352.232 225.062" />
       <Point id="2" Intensity ="17.2353" Positon="175.421 224.833" />
       <Point id="3" Intensity ="15.5882" Positon="173.682 319.116" />
       <Point id="4" Intensity ="15.5569" Positon="226.362 390.51" />
       <Point id="5" Intensity ="13.7765" Positon="304.788 390.889" />
       <Point id="6" Intensity ="10.498" Positon="284.71 318.228" />
       <Point id="7" Intensity ="6.01569" Positon="243.604 224.003" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_193">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="193" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.9098"
      SegmentationPoints="353.006 225.341 245.056 223.83 175.25 225.156 353.479 320.14 284.198 318.39 174.081 319.26" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.4863" Positon="353.006 225.341" />
       <Point id="1" Intensity ="20.4078" Positon="353.479 320.14" />
       <Point id="2" Intensity ="18.0157" Positon="175.25 225.156" />
       <Point id="3" Intensity ="15.7529" Positon="226.007 390.718" />
       <Point id="4" Intensity ="14.9608" Positon="174.081 319.26" />
       <Point id="5" Intensity ="11.9255" Positon="304.615 390.292" />
       <Point id="6" Intensity ="11.8706" Positon="284.198 318.39" />
       <Point id="7" Intensity ="5.16863" Positon="245.056 223.83" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_194">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="194" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="87.9059"
      SegmentationPoints="353.863 225.778 245.604 224.328 176.499 224.597 353.804 320.392 282.998 318.301 174.739 318.999" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="20.8745" Positon="353.804 320.392" />
       <Point id="1" Intensity ="20.1843" Positon="353.863 225.778" />
       <Point id="2" Intensity ="16.9451" Positon="176.499 224.597" />
       <Point id="3" Intensity ="16.2471" Positon="226.078 390.69" />
       <Point id="4" Intensity ="15.4157" Positon="174.739 318.999" />
       <Point id="5" Intensity ="12.5804" Positon="304.511 390.315" />
       <Point id="6" Intensity ="8.24706" Positon="282.998 318.301" />
       <Point id="7" Intensity ="6.23922" Positon="245.604 224.328" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_195">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="195" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="93.8784"
      SegmentationPoints="353.871 225.791 248.36 224.345 176.632 224.877 353.852 320.513 281.164 318.534 174.7 319.344" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.3137" Positon="353.852 320.513" />
       <Point id="1" Intensity ="20.7882" Positon="353.871 225.791" />
       <Point id="2" Intensity ="16.9686" Positon="174.7 319.344" />
       <Point id="3" Intensity ="16.8196" Positon="176.632 224.877" />
       <Point id="4" Intensity ="15.9529" Positon="226.158 390.595" />
       <Point id="5" Intensity ="12.6431" Positon="304.653 390.436" />
       <Point id="6" Intensity ="9.2353" Positon="248.36 224.345" />
       <Point id="7" Intensity ="8.75294" Positon="281.164 318.534" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_196">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="196" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.4588"
      SegmentationPoints="354.246 226.15 249.401 224 176.964 225.036 354.039 320.624 280.612 318.924 174.68 319.626" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.3921" Positon="354.039 320.624" />
       <Point id="1" Intensity ="20.3804" Positon="354.246 226.15" />
       <Point id="2" Intensity ="19.8157" Positon="176.964 225.036" />
       <Point id="3" Intensity ="16.7804" Positon="174.68 319.626" />
       <Point id="4" Intensity ="15.251" Positon="226.618 390.249" />
       <Point id="5" Intensity ="13.2981" Positon="304.989 391.007" />
       <Point id="6" Intensity ="8.37255" Positon="280.612 318.924" />
       <Point id="7" Intensity ="3.71765" Positon="249.401 224" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_197">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="197" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.9647"
      SegmentationPoints="354.698 226.244 250.53 224 176.422 225.348 354.178 320.682 280.041 318.639 174.911 319.665" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="21.8078" Positon="354.178 320.682" />
       <Point id="1" Intensity ="20.9333" Positon="176.422 225.348" />
       <Point id="2" Intensity ="20.3569" Positon="354.698 226.244" />
       <Point id="3" Intensity ="16.098" Positon="226.137 390.655" />
       <Point id="4" Intensity ="14.3726" Positon="174.911 319.665" />
       <Point id="5" Intensity ="13.6824" Positon="304.899 390.813" />
       <Point id="6" Intensity ="9.98039" Positon="280.041 318.639" />
       <Point id="7" Intensity ="4.51373" Positon="250.53 224" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_198">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="198" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="90.8275"
      SegmentationPoints="354.69 226.881 252.028 225 176.321 225.757 353.947 320.861 278.165 319.202 174.777 320.186" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.8706" Positon="176.321 225.757" />
       <Point id="1" Intensity ="20.0627" Positon="353.947 320.861" />
       <Point id="2" Intensity ="19.4706" Positon="354.69 226.881" />
       <Point id="3" Intensity ="16.6275" Positon="226.203 390.515" />
       <Point id="4" Intensity ="14.2314" Positon="174.777 320.186" />
       <Point id="5" Intensity ="12.2079" Positon="304.716 390.438" />
       <Point id="6" Intensity ="7.32941" Positon="252.028 225" />
       <Point id="7" Intensity ="6.86275" Positon="278.165 319.202" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_199">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="199" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="91.102"
      SegmentationPoints="354.671 227.708 260 226 176.248 225.846 353.627 321.453 276.436 319.989 174.448 320.684" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="23.4274" Positon="354.671 227.708" />
       <Point id="1" Intensity ="19.3765" Positon="176.248 225.846" />
       <Point id="2" Intensity ="19.2667" Positon="353.627 321.453" />
       <Point id="3" Intensity ="17.0196" Positon="174.448 320.684" />
       <Point id="4" Intensity ="15.9255" Positon="226.332 390.516" />
       <Point id="5" Intensity ="13.1843" Positon="304.781 390.775" />
       <Point id="6" Intensity ="10.7608" Positon="276.436 319.989" />
       <Point id="7" Intensity ="1.25098" Positon="260 226" />
       </FiducialPointCandidates>
  </TestCase>
  <TestCase id="SegmentationTest_VLCUS_RandomStepperMotionData2_200">
    <Input ImageSeqFileName="SegmentationTest_VLCUS_RandomStepperMotionData2.igs.mha" ImageSeqFrameIndex="200" />
    <Output SegmentationSuccess="1"
      SegmentationQualityInIntensityScore="93.5059"
      SegmentationPoints="355.068 227.336 256.102 225.824 176.501 226.207 354.397 321.449 275.57 319.141 174.863 320.919" />
     <FiducialPointCandidates>
       <Point id="0" Intensity ="22.7843" Positon="355.068 227.336" />
       <Point id="1" Intensity ="19.7529" Positon="176.501 226.207" />
       <Point id="2" Intensity ="19.3765" Positon="354.397 321.449" />
       <Point id="3" Intensity ="17.9451" Positon="174.863 320.919" />
       <Point id="4" Intensity ="16" Positon="226.199 390.569" />
       <Point id="5" Intensity ="12.5294" Positon="304.809 390.523" />
       <Point id="6" Intensity ="7.85883" Positon="256.102 225.824" />
       <Point id="7" Intensity ="5.78824" Positon="275.57 319.141" />
       </FiducialPointCandidates>
  </TestCase>
 <Statistics>
  <Segmentation MeanFoundFiducialsCount="5.85075" MeanFiducialCandidateCount="8.38308" />
 </Statistics>
</TestResults>
