<?xml version="1.0"?>
<!--
  Aerosonde small UAS for wellclear.
  Data: Beard & McLain, Small Unmanned Aircraft (2012), Appendix E and supplement
  (see shared/reference/aerosonde.md). SI units, angles in radians, body axes.

  Structural frame: x aft, y right, z up, origin at the CG; the aerodynamic reference
  point is the CG, so the book's moment coefficients apply unchanged.

  Lift:  CL(alpha) = (1 - s) (CL0 + CLa alpha) + s 2 sign(alpha) sin^2(alpha) cos(alpha),
         s = sigma(alpha) the book's stall blend (M = 50, alpha0 = 0.47), tabulated below,
         plus CL_q q c/(2V) and CL_de de.
  Drag:  CD(alpha) = (1 - s) (CD_p + (CL0 + CLa alpha)^2 / (pi e AR)) + s (CD_p + 2 sin^2 alpha)
         with CD_p = 0.043, the value of the authors' parameter files since their 2025
         correction (App. E's printed table has C_D_p = 0, an L/D of about 65: superseded);
         plus CD_de |de|.
  Surfaces (Beard's signs): de > 0 trailing edge down (nose down), da > 0 rolls right,
  dr > 0 yaws left.  C_n_p = -0.069 as in the authors' MATLAB and Simulink files (their
  Python file has +0.069): the negative sign is the wing's adverse yaw in a roll,
  C_n_p ~ -C_L/8 (-0.08 at the 22 m/s trim), and the stored rows are flown with it.
  Travel: elevator +-45 deg (the book's trim needs -12 deg at 22 m/s and ~-40 deg at
  14 m/s), aileron and rudder +-25 deg.
  Trim: harness.flight.trim trims the model itself (JSBSim's trim cannot start the electric
  propeller from rest), writing fcs/{elevator,aileron,rudder,throttle}-cmd-norm.
-->
<fdm_config name="aerosonde" version="2.0" release="ALPHA">
  <fileheader>
    <author>wellclear</author>
    <description>Aerosonde small UAS from Beard and McLain (2012), Appendix E</description>
  </fileheader>

  <metrics>
    <wingarea unit="M2"> 0.55 </wingarea>
    <wingspan unit="M"> 2.8956 </wingspan>
    <chord unit="M"> 0.18994 </chord>
    <htailarea unit="M2"> 0.1 </htailarea>
    <htailarm unit="M"> 1.0 </htailarm>
    <vtailarea unit="M2"> 0.05 </vtailarea>
    <vtailarm unit="M"> 1.0 </vtailarm>
    <location name="AERORP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> -0.3 </x> <y> 0.0 </y> <z> 0.05 </z> </location>
    <location name="VRP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </metrics>

  <mass_balance>
    <ixx unit="KG*M2"> 0.8244 </ixx>
    <iyy unit="KG*M2"> 1.135 </iyy>
    <izz unit="KG*M2"> 1.759 </izz>
    <ixz unit="KG*M2"> -0.1204 </ixz>
    <emptywt unit="KG"> 11.0 </emptywt>
    <location name="CG" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <!-- Nose and main skids: the ground is touched (and harness.flight.ownship raises at
         1 m above it), never flown through.  Each contact costs ~5 % of a JSBSim step. -->
    <contact type="STRUCTURE" name="NOSE_SKID">
      <location unit="M"> <x> -0.40 </x> <y> 0.0 </y> <z> -0.20 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 3000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 200 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="LEFT_SKID">
      <location unit="M"> <x> 0.05 </x> <y> -0.30 </y> <z> -0.20 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 3000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 200 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="RIGHT_SKID">
      <location unit="M"> <x> 0.05 </x> <y> 0.30 </y> <z> -0.20 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 3000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 200 </damping_coeff>
    </contact>
  </ground_reactions>

  <external_reactions>
    <!-- The propeller's thrust along the body x axis and its torque on the airframe (the
         book's -Q_p in the rolling moment), from the motor model in the FCS's Throttle
         channel (fcs/motor-thrust-lbs, fcs/motor-torque-lbsft). -->
    <force name="propeller" frame="BODY" unit="LBS">
      <function> <property> fcs/motor-thrust-lbs </property> </function>
      <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
      <direction> <x> 1 </x> <y> 0 </y> <z> 0 </z> </direction>
    </force>
    <moment name="propeller-torque" frame="BODY" unit="LBSFT">
      <function> <property> fcs/motor-torque-lbsft </property> </function>
      <direction> <x> -1 </x> <y> 0 </y> <z> 0 </z> </direction>
    </moment>
  </external_reactions>

  <system file="aerosonde_autopilot"/>

  <flight_control name="aerosonde_fcs">
    <!-- Surface = trim + servo(autopilot increment), clipped to the travel limits.
         The trim (the -cmd-norm inputs times the travel limit, set by harness.flight.trim)
         is static; the autopilot increment (radians) goes through a servo:
         first-order lag (25 ms) and rate limit (5 rad/s). -->
    <!-- the trim's throttle (no JSBSim engine declares it: the motor is in the Throttle channel) -->
    <property value="0.0"> fcs/throttle-cmd-norm </property>
    <property value="0.7854"> fcs/elevator-max-rad </property>
    <property value="0.4363"> fcs/aileron-max-rad </property>
    <property value="0.4363"> fcs/rudder-max-rad </property>

    <channel name="Pitch">
      <actuator name="fcs/elevator-servo-rad">
        <input> ap/elevator-rad </input>
        <lag> 40 </lag>
        <rate_limit> 5.0 </rate_limit>
        <clipto> <min> -1.5708 </min> <max> 1.5708 </max> </clipto>
      </actuator>
      <fcs_function name="fcs/elevator-sum-rad">
        <function>
          <sum>
            <product> <property> fcs/elevator-max-rad </property> <property> fcs/elevator-cmd-norm </property> </product>
            <property> fcs/elevator-servo-rad </property>
          </sum>
        </function>
        <clipto> <min> -0.7854 </min> <max> 0.7854 </max> </clipto>
        <output> fcs/elevator-pos-rad </output>
      </fcs_function>
    </channel>

    <channel name="Roll">
      <actuator name="fcs/aileron-servo-rad">
        <input> ap/aileron-rad </input>
        <lag> 40 </lag>
        <rate_limit> 5.0 </rate_limit>
        <clipto> <min> -0.8726 </min> <max> 0.8726 </max> </clipto>
      </actuator>
      <fcs_function name="fcs/aileron-sum-rad">
        <function>
          <sum>
            <product> <property> fcs/aileron-max-rad </property> <property> fcs/aileron-cmd-norm </property> </product>
            <property> fcs/aileron-servo-rad </property>
          </sum>
        </function>
        <clipto> <min> -0.4363 </min> <max> 0.4363 </max> </clipto>
        <output> fcs/aileron-pos-rad </output>
      </fcs_function>
    </channel>

    <channel name="Yaw">
      <actuator name="fcs/rudder-servo-rad">
        <input> ap/rudder-rad </input>
        <lag> 40 </lag>
        <rate_limit> 5.0 </rate_limit>
        <clipto> <min> -0.8726 </min> <max> 0.8726 </max> </clipto>
      </actuator>
      <fcs_function name="fcs/rudder-sum-rad">
        <function>
          <sum>
            <product> <property> fcs/rudder-max-rad </property> <property> fcs/rudder-cmd-norm </property> </product>
            <property> fcs/rudder-servo-rad </property>
          </sum>
        </function>
        <clipto> <min> -0.4363 </min> <max> 0.4363 </max> </clipto>
        <output> fcs/rudder-pos-rad </output>
      </fcs_function>
    </channel>

    <channel name="Throttle">
      <!-- The motor and propeller of Beard & McLain's supplement (ch. 4, eqs. 4.19-4.21
           of the 2nd-edition update): throttle = V_in / V_max (44.4 V); the propeller speed
           Omega solves Q_motor = Q_prop,
             a Omega^2 + b Omega + c = 0,  a = rho D^5 C_Q0 / (2 pi)^2,
             b = rho D^4 C_Q1 Va / (2 pi) + K_Q^2 / R,
             c = rho D^3 C_Q2 Va^2 - K_Q V_in / R + K_Q i0,
           and thrust T = rho D^4 C_T0 Omega^2/(4 pi^2) + rho D^3 C_T1 Va Omega/(2 pi)
           + rho D^2 C_T2 Va^2 (torque Q likewise with C_Q).  KV 145 rpm/V (K_V = K_Q =
           0.0658572 V s/rad), R 0.042 ohm, i0 1.5 A, D 20 in; C_T = 0.09357 - 0.06044 J
           - 0.1079 J^2, C_Q = 0.005230 + 0.004970 J - 0.01664 J^2 (J = 2 pi Va / (Omega D)).
           The propeller is at its steady speed (no spin-up state), as in the book; Omega is
           kept >= 0 and the discriminant >= 0 (no real root: the propeller stands). -->
      <fcs_function name="fcs/throttle-sum-norm">
        <function>
          <sum>
            <property> fcs/throttle-cmd-norm </property>
            <property> ap/throttle-delta-norm </property>
          </sum>
        </function>
        <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
        <output> fcs/throttle-pos-norm </output>
      </fcs_function>
      <fcs_function name="fcs/motor-airspeed-mps">
        <function> <product> <property> velocities/vt-fps </property> <value> 0.3048 </value> </product> </function>
      </fcs_function>
      <fcs_function name="fcs/motor-rho-kgm3">
        <function> <product> <property> atmosphere/rho-slugs_ft3 </property> <value> 515.3788 </value> </product> </function>
      </fcs_function>
      <fcs_function name="fcs/motor-a">
        <!-- rho D^5 C_Q0 / (2 pi)^2 -->
        <function> <product> <property> fcs/motor-rho-kgm3 </property> <value> 4.48188e-6 </value> </product> </function>
      </fcs_function>
      <fcs_function name="fcs/motor-b">
        <!-- rho D^4 C_Q1 Va / (2 pi) + K_Q^2 / R -->
        <function>
          <sum>
            <product> <property> fcs/motor-rho-kgm3 </property> <property> fcs/motor-airspeed-mps </property> <value> 5.26783e-5 </value> </product>
            <value> 0.103266 </value>
          </sum>
        </function>
      </fcs_function>
      <fcs_function name="fcs/motor-c">
        <!-- rho D^3 C_Q2 Va^2 - K_Q V_in / R + K_Q i0 (V_in = 44.4 V x throttle) -->
        <function>
          <sum>
            <product> <property> fcs/motor-rho-kgm3 </property> <property> fcs/motor-airspeed-mps </property> <property> fcs/motor-airspeed-mps </property> <value> -2.18145e-3 </value> </product>
            <product> <property> fcs/throttle-pos-norm </property> <value> -69.6205 </value> </product>
            <value> 0.0987858 </value>
          </sum>
        </function>
      </fcs_function>
      <fcs_function name="fcs/motor-omega-rad_sec">
        <function>
          <max>
            <value> 0.0 </value>
            <quotient>
              <difference>
                <pow>
                  <max>
                    <value> 0.0 </value>
                    <difference>
                      <product> <property> fcs/motor-b </property> <property> fcs/motor-b </property> </product>
                      <product> <value> 4.0 </value> <property> fcs/motor-a </property> <property> fcs/motor-c </property> </product>
                    </difference>
                  </max>
                  <value> 0.5 </value>
                </pow>
                <property> fcs/motor-b </property>
              </difference>
              <product> <value> 2.0 </value> <property> fcs/motor-a </property> </product>
            </quotient>
          </max>
        </function>
      </fcs_function>
      <fcs_function name="fcs/motor-thrust-n">
        <!-- rho (D^4 C_T0 Omega^2 / (4 pi^2) + D^3 C_T1 Va Omega / (2 pi) + D^2 C_T2 Va^2) -->
        <function>
          <product>
            <property> fcs/motor-rho-kgm3 </property>
            <sum>
              <product> <value> 1.57844e-4 </value> <property> fcs/motor-omega-rad_sec </property> <property> fcs/motor-omega-rad_sec </property> </product>
              <product> <value> -1.26108e-3 </value> <property> fcs/motor-airspeed-mps </property> <property> fcs/motor-omega-rad_sec </property> </product>
              <product> <value> -2.78451e-2 </value> <property> fcs/motor-airspeed-mps </property> <property> fcs/motor-airspeed-mps </property> </product>
            </sum>
          </product>
        </function>
      </fcs_function>
      <fcs_function name="fcs/motor-torque-nm">
        <!-- rho (D^5 C_Q0 Omega^2 / (4 pi^2) + D^4 C_Q1 Va Omega / (2 pi) + D^3 C_Q2 Va^2) -->
        <function>
          <product>
            <property> fcs/motor-rho-kgm3 </property>
            <sum>
              <product> <value> 4.48188e-6 </value> <property> fcs/motor-omega-rad_sec </property> <property> fcs/motor-omega-rad_sec </property> </product>
              <product> <value> 5.26783e-5 </value> <property> fcs/motor-airspeed-mps </property> <property> fcs/motor-omega-rad_sec </property> </product>
              <product> <value> -2.18145e-3 </value> <property> fcs/motor-airspeed-mps </property> <property> fcs/motor-airspeed-mps </property> </product>
            </sum>
          </product>
        </function>
      </fcs_function>
      <fcs_function name="fcs/motor-current-a">
        <!-- (V_in - K_V Omega) / R: the battery current (negative: the propeller windmills) -->
        <function>
          <quotient>
            <difference>
              <product> <property> fcs/throttle-pos-norm </property> <value> 44.4 </value> </product>
              <product> <property> fcs/motor-omega-rad_sec </property> <value> 0.0658572 </value> </product>
            </difference>
            <value> 0.042 </value>
          </quotient>
        </function>
      </fcs_function>
      <fcs_function name="fcs/motor-thrust-lbs">
        <function> <quotient> <property> fcs/motor-thrust-n </property> <value> 4.4482216 </value> </quotient> </function>
      </fcs_function>
      <fcs_function name="fcs/motor-torque-lbsft">
        <function> <quotient> <property> fcs/motor-torque-nm </property> <value> 1.3558179 </value> </quotient> </function>
      </fcs_function>
    </channel>
  </flight_control>

  <aerodynamics>
    <axis name="LIFT">
      <function name="aero/force/lift-alpha">
        <description> Lift with the stall blend </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <table>
            <independentVar lookup="row"> aero/alpha-rad </independentVar>
            <tableData>
             -1.200   -0.6296
             -1.100   -0.7205
             -1.000   -0.7651
             -0.900   -0.7628
             -0.800   -0.7171
             -0.700   -0.6349
             -0.600   -0.5302
             -0.580   -0.5127
             -0.560   -0.5049
             -0.540   -0.5222
             -0.520   -0.5999
             -0.500   -0.7996
             -0.480   -1.1653
             -0.460   -1.5965
             -0.440   -1.8899
             -0.420   -1.9879
             -0.400   -1.9632
             -0.380   -1.8837
             -0.360   -1.7833
             -0.340   -1.6752
             -0.320   -1.5644
             -0.300   -1.4527
             -0.250   -1.1725
             -0.200   -0.8920
             -0.150   -0.6115
             -0.100   -0.3310
             -0.050   -0.0505
             -0.000    0.2300
              0.050    0.5105
              0.100    0.7910
              0.150    1.0715
              0.200    1.3520
              0.250    1.6325
              0.300    1.9126
              0.320    2.0242
              0.340    2.1345
              0.360    2.2414
              0.380    2.3387
              0.400    2.4097
              0.420    2.4130
              0.440    2.2660
              0.460    1.8828
              0.480    1.3389
              0.500    0.8835
              0.520    0.6347
              0.540    0.5357
              0.560    0.5099
              0.580    0.5146
              0.600    0.5309
              0.700    0.6349
              0.800    0.7171
              0.900    0.7628
              1.000    0.7651
              1.100    0.7205
              1.200    0.6296
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/force/lift-q">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> aero/ci2vel </property> <property> velocities/q-aero-rad_sec </property>
          <value> 7.95 </value>
        </product>
      </function>
      <function name="aero/force/lift-de">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> fcs/elevator-pos-rad </property> <value> 0.13 </value>
        </product>
      </function>
    </axis>

    <axis name="DRAG">
      <function name="aero/force/drag-alpha">
        <description> Drag polar with the stall blend </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <table>
            <independentVar lookup="row"> aero/alpha-rad </independentVar>
            <tableData>
             -1.200    1.7804
             -1.100    1.6315
             -1.000    1.4591
             -0.900    1.2702
             -0.800    1.0722
             -0.700    0.8730
             -0.600    0.6800
             -0.580    0.6421
             -0.560    0.6033
             -0.540    0.5615
             -0.520    0.5120
             -0.500    0.4469
             -0.480    0.3616
             -0.460    0.2716
             -0.440    0.2042
             -0.420    0.1652
             -0.400    0.1432
             -0.380    0.1290
             -0.360    0.1180
             -0.340    0.1085
             -0.320    0.0999
             -0.300    0.0920
             -0.250    0.0749
             -0.200    0.0615
             -0.150    0.0517
             -0.100    0.0455
             -0.050    0.0431
             -0.000    0.0442
              0.050    0.0490
              0.100    0.0575
              0.150    0.0696
              0.200    0.0854
              0.250    0.1048
              0.300    0.1279
              0.320    0.1382
              0.340    0.1492
              0.360    0.1609
              0.380    0.1740
              0.400    0.1897
              0.420    0.2116
              0.440    0.2473
              0.460    0.3059
              0.480    0.3833
              0.500    0.4578
              0.520    0.5168
              0.540    0.5634
              0.560    0.6040
              0.580    0.6424
              0.600    0.6801
              0.700    0.8730
              0.800    1.0722
              0.900    1.2702
              1.000    1.4591
              1.100    1.6315
              1.200    1.7804
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/force/drag-de">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <abs> <property> fcs/elevator-pos-rad </property> </abs> <value> 0.0135 </value>
        </product>
      </function>
    </axis>

    <axis name="SIDE">
      <function name="aero/force/side">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <sum>
            <product> <value> -0.98 </value> <property> aero/beta-rad </property> </product>
            <product> <value> 0.075 </value> <property> fcs/aileron-pos-rad </property> </product>
            <product> <value> 0.19 </value> <property> fcs/rudder-pos-rad </property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="ROLL">
      <function name="aero/moment/roll">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <sum>
            <product> <value> -0.13 </value> <property> aero/beta-rad </property> </product>
            <product> <value> -0.51 </value> <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> </product>
            <product> <value> 0.25 </value> <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> </product>
            <product> <value> 0.17 </value> <property> fcs/aileron-pos-rad </property> </product>
            <product> <value> 0.0024 </value> <property> fcs/rudder-pos-rad </property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="PITCH">
      <function name="aero/moment/pitch">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> metrics/cbarw-ft </property>
          <sum>
            <value> 0.0135 </value>
            <product> <value> -2.74 </value> <property> aero/alpha-rad </property> </product>
            <product> <value> -38.21 </value> <property> aero/ci2vel </property> <property> velocities/q-aero-rad_sec </property> </product>
            <product> <value> -0.99 </value> <property> fcs/elevator-pos-rad </property> </product>
          </sum>
        </product>
      </function>
    </axis>

    <axis name="YAW">
      <function name="aero/moment/yaw">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <sum>
            <product> <value> 0.073 </value> <property> aero/beta-rad </property> </product>
            <product> <value> -0.069 </value> <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> </product>
            <product> <value> -0.095 </value> <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> </product>
            <product> <value> -0.011 </value> <property> fcs/aileron-pos-rad </property> </product>
            <product> <value> -0.069 </value> <property> fcs/rudder-pos-rad </property> </product>
          </sum>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
