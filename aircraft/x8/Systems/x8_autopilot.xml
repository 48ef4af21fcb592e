<?xml version="1.0"?>
<!--
  wellclear autopilot for the Skywalker X8 (runs inside JSBSim at the model rate): the
  Aerosonde's command interface (aircraft/systems/aerosonde_autopilot.xml), its loops retuned
  for a flying wing without a rudder.

  Commands (set by harness.flight.ownship.Ownship):
    ap/engage               0 = off (outputs zero, integrators reset), 1 = on
    ap/course-cmd-rad       course over ground, rad from true north
    ap/altitude-cmd-m       altitude above sea level, m
    ap/airspeed-cmd-mps     true airspeed, m/s
  Settings (the defaults are aircraft/x8/aircraft.toml's limits):
    ap/bank-limit-rad         bank angle limit (30 deg; the command stays 3 % inside)
    ap/climb-rate-limit-mps   climb rate limit of the altitude loop (5 m/s; the model's motor
                              could climb faster, see aircraft.toml)
    ap/descent-rate-limit-mps descent rate limit (2 m/s: with the propeller giving no drag at
                              idle, the glide's sink at 16 m/s is 1.5 m/s, at 22 m/s 3.1)
    ap/pitch-limit-rad        pitch command limit (0.35 rad)
    ap/theta-trim-rad       pitch attitude at trim (set by the Ownship after its trim)
  Outputs (increments on the trimmed virtual surfaces, mixed into the elevons by the FCS;
  zero while disengaged): ap/aileron-rad, ap/elevator-rad, ap/throttle-delta-norm.

  Guidance (channel "AP guidance", docs/guidance.md): with ap/guidance/engage set, the
  path manager's segment in ap/guidance/* (a line, its fillet, the line after it; set by
  harness.flight.mission.GuidedOwnship) is flown by the vector fields of Beard & McLain
  ch. 10 (alg. 3, 4) with half-plane switching (alg. 6), which write ap/course-cmd-rad and
  ap/altitude-cmd-m; ap/guidance/passed-time-s tells Python when the segment ended.

  Loops (Beard & McLain ch. 6 structure):
    course -> bank (P, limited, smoothed by a 0.5 s lag); bank -> aileron (PI with
    conditional integration + roll-rate damping + washed-out sideslip).  No rudder: the
    paper's model has an unstable Dutch roll (1.6 s period, damping ratio -0.08 at 22 m/s,
    aircraft/x8_reference.py linearised), and the aileron, which through the large Jxz yaws
    the airframe as much as it rolls it, damps it: the sideslip, washed out (1 s) so that
    the steady slip of a turn does not roll the aircraft further, fed back to the aileron
    (damping ratio > 0.5 from 14 to 28 m/s with the roll loop closed).  The lateral gains are
    not scheduled with qbar: scheduled, the sideslip loop is unstable at 14 m/s.
    altitude -> climb rate (P, limited 4 % inside the climb limit, slewed) -> pitch
    (flight-path feed-forward + PI); the climb-rate and pitch integrators integrate only
    near their targets and hold while the pitch command is at its limit, so that a step
    stays within the climb and pitch limits (tests/aircraft/test_autopilot_limits.py);
    pitch -> elevator (PI + pitch-rate damping);
    airspeed -> throttle (PI, anti-windup at the throttle stops, climb-rate feed-forward).
  The pitch loop's gains are scheduled with qbar_ref / qbar (qbar_ref: 22 m/s at 200 m).
  Measured (docs/x8.md): a +50 m step at 22 m/s reaches 90 % in 9.75 s (the 5 m/s climb
  limit), a 90 deg course change holds the sideslip within 3.4 deg at 22 m/s.
-->
<system name="x8_autopilot">
  <property value="0"> ap/engage </property>
  <property value="0"> ap/course-cmd-rad </property>
  <property value="200"> ap/altitude-cmd-m </property>
  <property value="22"> ap/airspeed-cmd-mps </property>
  <property value="0.5236"> ap/bank-limit-rad </property>
  <property value="5.0"> ap/climb-rate-limit-mps </property>
  <property value="2.0"> ap/descent-rate-limit-mps </property>
  <property value="0.0"> ap/theta-trim-rad </property>
  <property value="0.35"> ap/pitch-limit-rad </property>
  <property value="6.07"> ap/qbar-ref-psf </property>

  <!-- guidance: the segment flown (set by harness.flight.mission.GuidedOwnship) -->
  <property value="0"> ap/guidance/engage </property>
  <property value="0"> ap/guidance/mode </property>
  <property value="-1"> ap/guidance/passed-time-s </property>
  <property value="0"> ap/guidance/east-per-rad </property>
  <property value="0"> ap/guidance/field-gain </property>
  <property value="0"> ap/guidance/k-path-per-m </property>
  <property value="0"> ap/guidance/k-orbit </property>
  <property value="0"> ap/guidance/transition-lead-s-per-fps </property>
  <property value="0"> ap/guidance/altitude-lead-s-per-fps </property>
  <property value="0"> ap/guidance/inv-course-kp </property>
  <property value="0"> ap/guidance/qn </property>
  <property value="0"> ap/guidance/qe </property>
  <property value="0"> ap/guidance/chi-q-rad </property>
  <property value="0"> ap/guidance/r-cross-m </property>
  <property value="0"> ap/guidance/r-dot-m </property>
  <property value="1"> ap/guidance/length-m </property>
  <property value="0"> ap/guidance/h0-m </property>
  <property value="0"> ap/guidance/h1-m </property>
  <property value="0"> ap/guidance/z-dot-m </property>
  <property value="0"> ap/guidance/tangent-m </property>
  <property value="0"> ap/guidance/fillet </property>
  <property value="0"> ap/guidance/cn-m </property>
  <property value="0"> ap/guidance/ce-m </property>
  <property value="1"> ap/guidance/radius-m </property>
  <property value="0"> ap/guidance/lam </property>
  <property value="0"> ap/guidance/ff-per-fps </property>
  <property value="0"> ap/guidance/xqn </property>
  <property value="0"> ap/guidance/xqe </property>
  <property value="0"> ap/guidance/x-dot-m </property>
  <property value="0"> ap/guidance/sn-m </property>
  <property value="0"> ap/guidance/se-m </property>
  <property value="0"> ap/guidance/s-dot-m </property>
  <property value="0"> ap/guidance/arc-start-rad </property>
  <property value="1"> ap/guidance/arc-rad </property>
  <property value="0"> ap/guidance/next-h1-m </property>
  <property value="1"> ap/guidance/next-length-m </property>
  <property value="0"> ap/guidance/next-qn </property>
  <property value="0"> ap/guidance/next-qe </property>
  <property value="0"> ap/guidance/next-chi-q-rad </property>
  <property value="0"> ap/guidance/next-r-cross-m </property>
  <property value="0"> ap/guidance/next-r-dot-m </property>
  <property value="0"> ap/guidance/next-h0-m </property>

  <!-- gains -->
  <property value="1.0"> ap/gain/course-kp </property>
  <property value="2.0"> ap/gain/roll-cmd-bandwidth </property>
  <property value="0.45"> ap/gain/roll-kp </property>
  <property value="0.2"> ap/gain/roll-ki </property>
  <property value="0.2"> ap/gain/roll-kd </property>
  <property value="1.5"> ap/gain/sideslip-aileron </property>
  <property value="1.0"> ap/gain/sideslip-washout </property>
    <property value="0.7"> ap/gain/altitude-kp </property>
  <property value="0.08"> ap/gain/climb-kp </property>
  <property value="0.04"> ap/gain/climb-ki </property>
  <property value="20.0"> ap/gain/climb-cmd-slew-mps2 </property>
  <property value="0.25"> ap/gain/climb-integrate-band-mps </property>
  <property value="0.96"> ap/gain/climb-limit-share </property>
  <property value="0.05"> ap/gain/pitch-integrate-band-rad </property>
  <property value="1.0"> ap/gain/pitch-kp </property>
  <property value="0.5"> ap/gain/pitch-ki </property>
  <property value="0.25"> ap/gain/pitch-kd </property>
  <property value="0.08"> ap/gain/speed-kp </property>
  <property value="0.015"> ap/gain/speed-ki </property>
  <property value="0.05"> ap/gain/throttle-climb-ff </property>

  <channel name="AP guidance" execute="ap/guidance/engage" execrate="2">
    <!-- the path manager's line and orbit following and its switching (harness/flight/guidance.py
         builds the segments, docs/guidance.md): runs only while ap/guidance/engage is set,
         and then writes ap/course-cmd-rad and ap/altitude-cmd-m -->
    <fcs_function name="ap/guidance/pn-m">
      <!-- the flat-earth NED position of harness/flight/ownship.py (east: N(lat) cos(lat) at the segment's start, within 1e-6 of it over 10 km) -->
      <function> <product> <value> 6335439.327292829 </value> <property> position/lat-geod-rad </property> </product> </function>
    </fcs_function>
    <fcs_function name="ap/guidance/pe-m">
      <function> <product> <property> ap/guidance/east-per-rad </property> <property> position/long-gc-rad </property> </product> </function>
    </fcs_function>
    <fcs_function name="ap/guidance/mode">
      <!-- alg. 6: 0 the line up to H(z, q) (crossed the transition lead early), 1 the fillet up to H(x, q_next) on the exit's side of its centre, 2 the next line (the segment has ended: Python loads the next one); Python sets 0 with each segment -->
      <function> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 0 </value> </eq> <ifthen> <ge> <sum> <product> <property> ap/guidance/pn-m </property> <property> ap/guidance/qn </property> </product> <product> <property> ap/guidance/pe-m </property> <property> ap/guidance/qe </property> </product> </sum> <difference> <property> ap/guidance/z-dot-m </property> <min> <product> <property> ap/guidance/transition-lead-s-per-fps </property> <property> velocities/vg-fps </property> </product> <property> ap/guidance/tangent-m </property> </min> </difference> </ge> <ifthen> <property> ap/guidance/fillet </property> <value> 1 </value> <value> 2 </value> </ifthen> <value> 0 </value> </ifthen> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 1 </value> </eq> <ifthen> <and> <ge> <sum> <product> <property> ap/guidance/pn-m </property> <property> ap/guidance/xqn </property> </product> <product> <property> ap/guidance/pe-m </property> <property> ap/guidance/xqe </property> </product> </sum> <difference> <property> ap/guidance/x-dot-m </property> <min> <product> <property> ap/guidance/transition-lead-s-per-fps </property> <property> velocities/vg-fps </property> </product> <property> ap/guidance/tangent-m </property> </min> </difference> </ge> <ge> <sum> <product> <property> ap/guidance/pn-m </property> <property> ap/guidance/sn-m </property> </product> <product> <property> ap/guidance/pe-m </property> <property> ap/guidance/se-m </property> </product> </sum> <property> ap/guidance/s-dot-m </property> </ge> </and> <value> 2 </value> <value> 1 </value> </ifthen> <property> ap/guidance/mode </property> </ifthen> </ifthen> </function>
    </fcs_function>
    <fcs_function name="ap/guidance/passed-time-s">
      <!-- when the segment ended (-1 while it has not) -->
      <function> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <ifthen> <lt> <property> ap/guidance/passed-time-s </property> <value> 0 </value> </lt> <property> simulation/sim-time-sec </property> <property> ap/guidance/passed-time-s </property> </ifthen> <value> -1 </value> </ifthen> </function>
    </fcs_function>
    <fcs_function name="ap/guidance/cross-track-m">
      <!-- position relative to the line flown: cross-track positive right of it, along-track from its start -->
      <function> <difference> <product> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <property> ap/guidance/next-qn </property> <property> ap/guidance/qn </property> </ifthen> <property> ap/guidance/pe-m </property> </product> <product> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <property> ap/guidance/next-qe </property> <property> ap/guidance/qe </property> </ifthen> <property> ap/guidance/pn-m </property> </product> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <property> ap/guidance/next-r-cross-m </property> <property> ap/guidance/r-cross-m </property> </ifthen> </difference> </function>
    </fcs_function>
    <fcs_function name="ap/guidance/along-track-m">
      <function> <difference> <sum> <product> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <property> ap/guidance/next-qn </property> <property> ap/guidance/qn </property> </ifthen> <property> ap/guidance/pn-m </property> </product> <product> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <property> ap/guidance/next-qe </property> <property> ap/guidance/qe </property> </ifthen> <property> ap/guidance/pe-m </property> </product> </sum> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <property> ap/guidance/next-r-dot-m </property> <property> ap/guidance/r-dot-m </property> </ifthen> </difference> </function>
    </fcs_function>
    <fcs_function name="ap/guidance/course-rad">
      <!-- alg. 3 (line: chi_q - chi_inf 2/pi atan(k_path e_py)) or alg. 4 (orbit, its turn feed-forward, never past the centre); not wrapped: the course loop wraps its error -->
      <function> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 1 </value> </eq> <sum> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <product> <property> ap/guidance/lam </property> <min> <value> 3.141592653589793 </value> <sum> <value> 1.5707963267948966 </value> <atan> <quotient> <product> <property> ap/guidance/k-orbit </property> <difference> <sqrt> <sum> <pow> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> <value> 2 </value> </pow> <pow> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <value> 2 </value> </pow> </sum> </sqrt> <property> ap/guidance/radius-m </property> </difference> </product> <property> ap/guidance/radius-m </property> </quotient> </atan> <product> <property> ap/guidance/inv-course-kp </property> <atan> <product> <property> ap/guidance/ff-per-fps </property> <property> velocities/vg-fps </property> </product> </atan> </product> </sum> </min> </product> </sum> <difference> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <property> ap/guidance/next-chi-q-rad </property> <property> ap/guidance/chi-q-rad </property> </ifthen> <product> <property> ap/guidance/field-gain </property> <atan> <product> <property> ap/guidance/k-path-per-m </property> <property> ap/guidance/cross-track-m </property> </product> </atan> </product> </difference> </ifthen> </function>
      <output> ap/course-cmd-rad </output>
    </fcs_function>
    <fcs_function name="ap/guidance/altitude-m">
      <!-- the leg's altitude profile read altitude_lead_s ahead (in a fillet: this leg's then the next one's) -->
      <function> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 1 </value> </eq> <ifthen> <le> <ifthen> <lt> <product> <property> ap/guidance/lam </property> <atan2> <sin> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </sin> <cos> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </cos> </atan2> </product> <value> 0 </value> </lt> <sum> <property> ap/guidance/along-track-m </property> <product> <property> ap/guidance/altitude-lead-s-per-fps </property> <property> velocities/vg-fps </property> </product> </sum> <sum> <property> ap/guidance/length-m </property> <product> <difference> <product> <value> 2 </value> <min> <value> 1 </value> <quotient> <product> <property> ap/guidance/lam </property> <atan2> <sin> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </sin> <cos> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </cos> </atan2> </product> <property> ap/guidance/arc-rad </property> </quotient> </min> </product> <value> 1 </value> </difference> <property> ap/guidance/tangent-m </property> </product> <product> <property> ap/guidance/altitude-lead-s-per-fps </property> <property> velocities/vg-fps </property> </product> </sum> </ifthen> <property> ap/guidance/length-m </property> </le> <sum> <property> ap/guidance/h0-m </property> <product> <quotient> <ifthen> <lt> <product> <property> ap/guidance/lam </property> <atan2> <sin> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </sin> <cos> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </cos> </atan2> </product> <value> 0 </value> </lt> <sum> <property> ap/guidance/along-track-m </property> <product> <property> ap/guidance/altitude-lead-s-per-fps </property> <property> velocities/vg-fps </property> </product> </sum> <sum> <property> ap/guidance/length-m </property> <product> <difference> <product> <value> 2 </value> <min> <value> 1 </value> <quotient> <product> <property> ap/guidance/lam </property> <atan2> <sin> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </sin> <cos> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </cos> </atan2> </product> <property> ap/guidance/arc-rad </property> </quotient> </min> </product> <value> 1 </value> </difference> <property> ap/guidance/tangent-m </property> </product> <product> <property> ap/guidance/altitude-lead-s-per-fps </property> <property> velocities/vg-fps </property> </product> </sum> </ifthen> <property> ap/guidance/length-m </property> </quotient> <difference> <property> ap/guidance/h1-m </property> <property> ap/guidance/h0-m </property> </difference> </product> </sum> <sum> <property> ap/guidance/h1-m </property> <product> <min> <value> 1 </value> <quotient> <difference> <ifthen> <lt> <product> <property> ap/guidance/lam </property> <atan2> <sin> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </sin> <cos> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </cos> </atan2> </product> <value> 0 </value> </lt> <sum> <property> ap/guidance/along-track-m </property> <product> <property> ap/guidance/altitude-lead-s-per-fps </property> <property> velocities/vg-fps </property> </product> </sum> <sum> <property> ap/guidance/length-m </property> <product> <difference> <product> <value> 2 </value> <min> <value> 1 </value> <quotient> <product> <property> ap/guidance/lam </property> <atan2> <sin> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </sin> <cos> <difference> <atan2> <difference> <property> ap/guidance/pe-m </property> <property> ap/guidance/ce-m </property> </difference> <difference> <property> ap/guidance/pn-m </property> <property> ap/guidance/cn-m </property> </difference> </atan2> <property> ap/guidance/arc-start-rad </property> </difference> </cos> </atan2> </product> <property> ap/guidance/arc-rad </property> </quotient> </min> </product> <value> 1 </value> </difference> <property> ap/guidance/tangent-m </property> </product> <product> <property> ap/guidance/altitude-lead-s-per-fps </property> <property> velocities/vg-fps </property> </product> </sum> </ifthen> <property> ap/guidance/length-m </property> </difference> <property> ap/guidance/next-length-m </property> </quotient> </min> <difference> <property> ap/guidance/next-h1-m </property> <property> ap/guidance/h1-m </property> </difference> </product> </sum> </ifthen> <sum> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <property> ap/guidance/next-h0-m </property> <property> ap/guidance/h0-m </property> </ifthen> <product> <max> <value> 0 </value> <min> <value> 1 </value> <quotient> <sum> <property> ap/guidance/along-track-m </property> <product> <property> ap/guidance/altitude-lead-s-per-fps </property> <property> velocities/vg-fps </property> </product> </sum> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <property> ap/guidance/next-length-m </property> <property> ap/guidance/length-m </property> </ifthen> </quotient> </min> </max> <difference> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <property> ap/guidance/next-h1-m </property> <property> ap/guidance/h1-m </property> </ifthen> <ifthen> <eq> <property> ap/guidance/mode </property> <value> 2 </value> </eq> <property> ap/guidance/next-h0-m </property> <property> ap/guidance/h0-m </property> </ifthen> </difference> </product> </sum> </ifthen> </function>
      <output> ap/altitude-cmd-m </output>
    </fcs_function>
  </channel>

  <channel name="AP common">
    <!-- -1 resets the integrators while disengaged, 0 lets them run -->
    <switch name="ap/integrator-trigger">
      <default value="0"/>
      <test value="-1"> ap/engage lt 0.5 </test>
    </switch>
    <fcs_function name="ap/airspeed-mps">
      <function> <product> <property> velocities/vt-fps </property> <value> 0.3048 </value> </product> </function>
    </fcs_function>
    <fcs_function name="ap/gain-schedule">
      <function>
        <quotient>
          <property> ap/qbar-ref-psf </property>
          <max> <property> aero/qbar-psf </property> <value> 1.0 </value> </max>
        </quotient>
      </function>
      <clipto> <min> 0.3 </min> <max> 3.0 </max> </clipto>
    </fcs_function>
  </channel>

  <channel name="AP lateral">
    <fcs_function name="ap/course-error-rad">
      <function>
        <atan2>
          <sin> <difference> <property> ap/course-cmd-rad </property> <property> flight-path/psi-gt-rad </property> </difference> </sin>
          <cos> <difference> <property> ap/course-cmd-rad </property> <property> flight-path/psi-gt-rad </property> </difference> </cos>
        </atan2>
      </function>
    </fcs_function>
    <fcs_function name="ap/roll-cmd-rad">
      <!-- zero while disengaged, so that the smoothing filter starts from wings level;
           limited 3 % inside the bank limit: the roll loop overshoots by up to ~0.4 deg -->
      <function>
        <product>
          <property> ap/engage </property>
          <max>
            <product> <value> -0.97 </value> <property> ap/bank-limit-rad </property> </product>
            <min>
              <product> <value> 0.97 </value> <property> ap/bank-limit-rad </property> </product>
              <product> <property> ap/gain/course-kp </property> <property> ap/course-error-rad </property> </product>
            </min>
          </max>
        </product>
      </function>
    </fcs_function>
    <lag_filter name="ap/roll-cmd-smooth-rad">
      <!-- smooths steps of the bank command so that the bank does not overshoot its limit -->
      <input> ap/roll-cmd-rad </input>
      <c1> ap/gain/roll-cmd-bandwidth </c1>
    </lag_filter>
    <summer name="ap/roll-error-rad">
      <input> ap/roll-cmd-smooth-rad </input>
      <input> -attitude/phi-rad </input>
    </summer>
    <switch name="ap/roll-integrator-trigger">
      <!-- conditional integration: hold while the bank error is large (roll-in) -->
      <default value="0"/>
      <test value="-1"> ap/engage lt 0.5 </test>
      <test logic="OR" value="1">
        ap/roll-error-rad gt 0.05
        ap/roll-error-rad lt -0.05
      </test>
    </switch>
    <pid name="ap/roll-pi">
      <input> ap/roll-error-rad </input>
      <kp> ap/gain/roll-kp </kp>
      <ki> ap/gain/roll-ki </ki>
      <kd> 0 </kd>
      <trigger> ap/roll-integrator-trigger </trigger>
    </pid>
    <washout_filter name="ap/sideslip-washout">
      <!-- the sideslip's oscillation (the Dutch roll), not the steady slip of a turn -->
      <input> aero/beta-rad </input>
      <c1> ap/gain/sideslip-washout </c1>
    </washout_filter>
    <fcs_function name="ap/aileron-rad">
      <function>
        <product>
          <property> ap/engage </property>
          <difference>
            <property> ap/roll-pi </property>
            <sum>
              <product> <property> ap/gain/roll-kd </property> <property> velocities/p-rad_sec </property> </product>
              <product> <value> -1 </value> <property> ap/gain/sideslip-aileron </property> <property> ap/sideslip-washout </property> </product>
            </sum>
          </difference>
        </product>
      </function>
    </fcs_function>

  </channel>

  <channel name="AP longitudinal">
    <fcs_function name="ap/climb-rate-cmd-mps">
      <function>
        <max>
          <product> <value> -1 </value> <property> ap/descent-rate-limit-mps </property> </product>
          <min>
            <!-- 4 % inside the limit: the climb loop overshoots its command by up to ~4 % -->
            <product> <property> ap/gain/climb-limit-share </property> <property> ap/climb-rate-limit-mps </property> </product>
            <product>
              <property> ap/gain/altitude-kp </property>
              <difference> <property> ap/altitude-cmd-m </property> <property> position/h-sl-meters </property> </difference>
            </product>
          </min>
        </max>
      </function>
    </fcs_function>
    <actuator name="ap/climb-rate-cmd-smooth-mps">
      <!-- a step of the climb-rate command reaches the pitch loop as a ramp: stepped, the
           pitch loop overshoots the pitch limit and the climb its rate limit -->
      <input> ap/climb-rate-cmd-mps </input>
      <rate_limit> ap/gain/climb-cmd-slew-mps2 </rate_limit>
    </actuator>
    <fcs_function name="ap/climb-rate-error-mps">
      <function>
        <difference>
          <property> ap/climb-rate-cmd-smooth-mps </property>
          <product> <property> velocities/h-dot-fps </property> <value> 0.3048 </value> </product>
        </difference>
      </function>
    </fcs_function>
    <switch name="ap/climb-integrator-trigger">
      <!-- anti-windup: -1 reset (disengaged); 1 hold while the climb-rate error is large
           (the transient of a new command) or the pitch command is at its limit in the
           error's direction -->
      <default value="0"/>
      <test value="-1"> ap/engage lt 0.5 </test>
      <test logic="OR" value="1">
        ap/climb-rate-error-mps gt ap/gain/climb-integrate-band-mps
        ap/climb-rate-error-mps lt -ap/gain/climb-integrate-band-mps
      </test>
      <test logic="AND" value="1">
        ap/pitch-cmd-rad ge ap/pitch-limit-rad
        ap/climb-rate-error-mps gt 0.0
      </test>
      <test logic="AND" value="1">
        ap/pitch-cmd-rad le -ap/pitch-limit-rad
        ap/climb-rate-error-mps lt 0.0
      </test>
    </switch>
    <pid name="ap/climb-pi">
      <input> ap/climb-rate-error-mps </input>
      <kp> ap/gain/climb-kp </kp>
      <ki> ap/gain/climb-ki </ki>
      <kd> 0 </kd>
      <trigger> ap/climb-integrator-trigger </trigger>
    </pid>
    <fcs_function name="ap/pitch-cmd-rad">
      <function>
        <sum>
          <property> ap/theta-trim-rad </property>
          <quotient>
            <property> ap/climb-rate-cmd-smooth-mps </property>
            <max> <property> ap/airspeed-mps </property> <value> 10 </value> </max>
          </quotient>
          <property> ap/climb-pi </property>
        </sum>
      </function>
      <clipto> <min> -ap/pitch-limit-rad </min> <max> ap/pitch-limit-rad </max> </clipto>
    </fcs_function>
    <summer name="ap/pitch-error-rad">
      <input> ap/pitch-cmd-rad </input>
      <input> -attitude/theta-rad </input>
    </summer>
    <switch name="ap/pitch-integrator-trigger">
      <!-- anti-windup: -1 reset (disengaged); 1 hold while the pitch error is large -->
      <default value="0"/>
      <test value="-1"> ap/engage lt 0.5 </test>
      <test logic="OR" value="1">
        ap/pitch-error-rad gt ap/gain/pitch-integrate-band-rad
        ap/pitch-error-rad lt -ap/gain/pitch-integrate-band-rad
      </test>
    </switch>
    <pid name="ap/pitch-pi">
      <input> ap/pitch-error-rad </input>
      <kp> ap/gain/pitch-kp </kp>
      <ki> ap/gain/pitch-ki </ki>
      <kd> 0 </kd>
      <trigger> ap/pitch-integrator-trigger </trigger>
    </pid>
    <fcs_function name="ap/elevator-rad">
      <!-- de > 0 is nose down -->
      <function>
        <product>
          <property> ap/engage </property>
          <property> ap/gain-schedule </property>
          <difference>
            <product> <property> ap/gain/pitch-kd </property> <property> velocities/q-rad_sec </property> </product>
            <property> ap/pitch-pi </property>
          </difference>
        </product>
      </function>
    </fcs_function>

    <summer name="ap/airspeed-error-mps">
      <input> ap/airspeed-cmd-mps </input>
      <input> -ap/airspeed-mps </input>
    </summer>
    <fcs_function name="ap/throttle-unclipped-norm">
      <!-- last frame's demand, for the anti-windup test below -->
      <function>
        <sum> <property> fcs/throttle-cmd-norm </property> <property> ap/throttle-delta-norm </property> </sum>
      </function>
    </fcs_function>
    <switch name="ap/speed-integrator-trigger">
      <!-- -1 reset (disengaged), 1 hold (throttle saturated in the error's direction) -->
      <default value="0"/>
      <test value="-1"> ap/engage lt 0.5 </test>
      <test logic="AND" value="1">
        ap/throttle-unclipped-norm ge 1.0
        ap/airspeed-error-mps gt 0.0
      </test>
      <test logic="AND" value="1">
        ap/throttle-unclipped-norm le 0.0
        ap/airspeed-error-mps lt 0.0
      </test>
    </switch>
    <pid name="ap/speed-pi">
      <input> ap/airspeed-error-mps </input>
      <kp> ap/gain/speed-kp </kp>
      <ki> ap/gain/speed-ki </ki>
      <kd> 0 </kd>
      <trigger> ap/speed-integrator-trigger </trigger>
    </pid>
    <fcs_function name="ap/throttle-delta-norm">
      <!-- PI on airspeed + feed-forward of the climb-rate command (thrust for m g sin gamma) -->
      <function>
        <product> <property> ap/engage </property>
        <sum>
          <property> ap/speed-pi </property>
          <product> <property> ap/gain/throttle-climb-ff </property> <property> ap/climb-rate-cmd-smooth-mps </property> </product>
        </sum>
        </product>
      </function>
      <clipto> <min> -1 </min> <max> 1 </max> </clipto>
    </fcs_function>
  </channel>
</system>
