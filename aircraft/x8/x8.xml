<?xml version="1.0"?>
<!--
  Skywalker X8 flying wing for wellclear.

  Sources (SI units, angles in radians, body axes):
  [G]  K. Gryte, R. Hann, M. Alam, J. Rohac, T. A. Johansen, T. I. Fossen, "Aerodynamic
       modeling of the Skywalker X8 fixed-wing unmanned aerial vehicle", ICUAS 2018, Dallas.
  [P]  x8_param.mat, the parameter file the authors published with [G] (github.com/krisgry/x8).
       PyFly (github.com/eivindeb/pyfly) ships an x8_param.mat of its own that differs from
       [P] in C_m_0, C_m_alpha, C_prop and k_motor; none of PyFly's values is used here
       except [N]'s stall blend below.  [P]'s README states the
       file's three departures from [G]'s tables, kept here: C_n_r is six times XFLR5's
       value (-0.072: XFLR5 under-predicts the winglets), C_l_0 = C_n_0 = C_Y_0 = 0 (symmetry;
       the tunnel's offsets came from the mounting), and C_m_0 0.0227, C_m_alpha -0.4629,
       C_m_de -0.2292 (fitted to flight experience, see [G]'s discussion).
  [N]  [G]'s nonlinear lift model (Beard & McLain's stall blend, eq. 4.10, fitted to the
       wind-tunnel data): M = 50, alpha_0 = 0.2670 rad (as PyFly quotes it: [P] has no stall).

  Mass 3.364 kg, inertia [P]: Jx 1.2290, Jy 0.1702, Jz 0.8808, Jxz 0.9343 kg m^2 (Beard's
  Jxz = integral of x z dm; JSBSim's <ixz> is minus that: -0.9343).  [P]'s README calls the
  inertia "based on very rough initial tests"; its principal moments (2.005, 0.170, 0.104)
  fail the triangle inequality, so no rigid body has it.  Kept as published: it is the
  inertia the paper's model is flown with.
  Geometry [P]: S 0.75 m^2, b 2.1 m, c 0.3571 m.  CG = aerodynamic reference point = origin.

  Lift:  CL = (1 - s) (CL0 + CLa alpha) + s 2 sign(alpha) sin^2(alpha) cos(alpha)
         + CL_q q c/(2V) + CL_de de,   s = sigma(alpha) of [N];
         CL0 0.0867, CLa 4.0203, CL_q 3.87, CL_de 0.2781 [P].
  Drag:  CD = (1 - s) (CD0 + CD_a1 alpha + CD_a2 alpha^2) + s 2 sin^2(alpha)
         + CD_b1 beta + CD_b2 beta^2 + CD_de de^2;  CD0 0.0197, CD_a1 0.0791, CD_a2 1.0555,
         CD_b1 -0.0058, CD_b2 0.1478, CD_de 0.0633, CD_q 0 [P].  Deviation: [P] has no stall
         and [N]'s own drag fit is a different polar (C_D_p 0.0102, e 0.9935); the blend to
         Beard's flat-plate drag past the stall is ours (it changes nothing below 0.2 rad).
  Pitch: Cm = Cm0 + Cm_a alpha + Cm_q q c/(2V) + Cm_de de; 0.0227, -0.4629, -1.3012,
         -0.2292 [P] (linear: no post-stall pitch break is modelled).
  Side:  CY_beta -0.2239, CY_p -0.1374, CY_r 0.0839, CY_da 0.0433 [P].
  Roll:  Cl_beta -0.0849, Cl_p -0.4042, Cl_r 0.0555, Cl_da 0.1202 [P].
  Yaw:   Cn_beta 0.0283, Cn_p 0.0044, Cn_r -0.0720, Cn_da -0.0034 [P].
  Surfaces ([G]'s and Beard's signs): de > 0 trailing edge down (nose down), da > 0 rolls
  right.  Two elevons, each +-30 deg (our choice; [G] gives no travel): left = de + da,
  right = de - da, each clipped, and the aerodynamics see de = (left + right)/2,
  da = (left - right)/2, so a large roll command eats into the pitch authority as on the
  aircraft.  No rudder: fcs/rudder-cmd-norm and fcs/rudder-pos-rad exist and do nothing.

  Propulsion [P] (the thrust model of the authors' simulator, Beard & McLain's 1st-edition
  eq. 4.18 with X8 values): T = 0.5 rho S_prop C_prop Vd (Vd - V), Vd = V + dt (k_motor - V),
  S_prop 0.1018 m^2, C_prop 1, k_motor 40 m/s, no propeller torque (k_T_P = 0).  It is a
  strong motor: 100 N static at full throttle (3 times the weight), see docs/x8.md.
  Trim: harness.flight.trim trims the model, writing fcs/{elevator,aileron,rudder,throttle}-cmd-norm.
-->
<fdm_config name="x8" version="2.0" release="ALPHA">
  <fileheader>
    <author>wellclear</author>
    <description>Skywalker X8 flying wing from Gryte et al. (2018), ICUAS</description>
  </fileheader>

  <metrics>
    <wingarea unit="M2"> 0.75 </wingarea>
    <wingspan unit="M"> 2.1 </wingspan>
    <chord unit="M"> 0.3571 </chord>
    <htailarea unit="M2"> 0.0 </htailarea>
    <htailarm unit="M"> 0.0 </htailarm>
    <vtailarea unit="M2"> 0.0 </vtailarea>
    <vtailarm unit="M"> 0.0 </vtailarm>
    <location name="AERORP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> -0.3 </x> <y> 0.0 </y> <z> 0.05 </z> </location>
    <location name="VRP" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </metrics>

  <mass_balance>
    <ixx unit="KG*M2"> 1.2290 </ixx>
    <iyy unit="KG*M2"> 0.1702 </iyy>
    <izz unit="KG*M2"> 0.8808 </izz>
    <ixz unit="KG*M2"> -0.9343 </ixz>
    <emptywt unit="KG"> 3.364 </emptywt>
    <location name="CG" unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <!-- Belly and wing-tip skids: the ground is touched (the Ownship raises at 1 m above it). -->
    <contact type="STRUCTURE" name="BELLY_SKID">
      <location unit="M"> <x> -0.20 </x> <y> 0.0 </y> <z> -0.10 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 1000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 70 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="LEFT_TIP">
      <location unit="M"> <x> 0.30 </x> <y> -1.05 </y> <z> -0.05 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 1000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 70 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="RIGHT_TIP">
      <location unit="M"> <x> 0.30 </x> <y> 1.05 </y> <z> -0.05 </z> </location>
      <static_friction> 0.8 </static_friction> <dynamic_friction> 0.5 </dynamic_friction>
      <spring_coeff unit="N/M"> 1000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 70 </damping_coeff>
    </contact>
  </ground_reactions>

  <external_reactions>
    <!-- The propeller's thrust along the body x axis (fcs/motor-thrust-lbs, Throttle channel). -->
    <force name="propeller" frame="BODY" unit="LBS">
      <function> <property> fcs/motor-thrust-lbs </property> </function>
      <location unit="M"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
      <direction> <x> 1 </x> <y> 0 </y> <z> 0 </z> </direction>
    </force>
  </external_reactions>

  <system file="x8_autopilot"/>

  <flight_control name="x8_fcs">
    <!-- Virtual surface = trim + servo(autopilot increment); the trim (the -cmd-norm inputs
         times the travel, set by harness.flight.trim) is static; the autopilot increment
         (rad) goes through a servo: first-order lag (25 ms) and rate limit (5 rad/s).
         The virtual elevator and aileron are mixed into the two elevons and back.
         fcs/rudder-cmd-norm and fcs/rudder-pos-rad are JSBSim's own FCS properties: they
         exist (the trim writes the first, reads the second) and nothing reads them here. -->
    <property value="0.0"> fcs/throttle-cmd-norm </property>
    <property value="0.5236"> fcs/elevator-max-rad </property>
    <property value="0.5236"> fcs/aileron-max-rad </property>
    <property value="0.5236"> fcs/elevon-max-rad </property>

    <channel name="Elevons">
      <actuator name="fcs/elevator-servo-rad">
        <input> ap/elevator-rad </input>
        <lag> 40 </lag>
        <rate_limit> 5.0 </rate_limit>
        <clipto> <min> -1.0472 </min> <max> 1.0472 </max> </clipto>
      </actuator>
      <actuator name="fcs/aileron-servo-rad">
        <input> ap/aileron-rad </input>
        <lag> 40 </lag>
        <rate_limit> 5.0 </rate_limit>
        <clipto> <min> -1.0472 </min> <max> 1.0472 </max> </clipto>
      </actuator>
      <fcs_function name="fcs/elevator-virtual-rad">
        <function>
          <sum>
            <product> <property> fcs/elevator-max-rad </property> <property> fcs/elevator-cmd-norm </property> </product>
            <property> fcs/elevator-servo-rad </property>
          </sum>
        </function>
      </fcs_function>
      <fcs_function name="fcs/aileron-virtual-rad">
        <function>
          <sum>
            <product> <property> fcs/aileron-max-rad </property> <property> fcs/aileron-cmd-norm </property> </product>
            <property> fcs/aileron-servo-rad </property>
          </sum>
        </function>
      </fcs_function>
      <fcs_function name="fcs/left-elevon-pos-rad">
        <function>
          <sum> <property> fcs/elevator-virtual-rad </property> <property> fcs/aileron-virtual-rad </property> </sum>
        </function>
        <clipto> <min> -0.5236 </min> <max> 0.5236 </max> </clipto>
      </fcs_function>
      <fcs_function name="fcs/right-elevon-pos-rad">
        <function>
          <difference> <property> fcs/elevator-virtual-rad </property> <property> fcs/aileron-virtual-rad </property> </difference>
        </function>
        <clipto> <min> -0.5236 </min> <max> 0.5236 </max> </clipto>
      </fcs_function>
      <fcs_function name="fcs/elevator-sum-rad">
        <function>
          <product>
            <value> 0.5 </value>
            <sum> <property> fcs/left-elevon-pos-rad </property> <property> fcs/right-elevon-pos-rad </property> </sum>
          </product>
        </function>
        <output> fcs/elevator-pos-rad </output>
      </fcs_function>
      <fcs_function name="fcs/aileron-sum-rad">
        <function>
          <product>
            <value> 0.5 </value>
            <difference> <property> fcs/left-elevon-pos-rad </property> <property> fcs/right-elevon-pos-rad </property> </difference>
          </product>
        </function>
        <output> fcs/aileron-pos-rad </output>
      </fcs_function>
    </channel>

    <channel name="Throttle">
      <!-- [P]'s thrust: T = 0.5 rho S_prop C_prop Vd (Vd - V), Vd = V + dt (k_motor - V),
           so Vd - V = dt (k_motor - V); 0.5 S_prop C_prop = 0.0509 m^2, k_motor 40 m/s. -->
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
      <fcs_function name="fcs/motor-slip-mps">
        <!-- Vd - V = dt (k_motor - V) -->
        <function>
          <product>
            <property> fcs/throttle-pos-norm </property>
            <difference> <value> 40.0 </value> <property> fcs/motor-airspeed-mps </property> </difference>
          </product>
        </function>
      </fcs_function>
      <fcs_function name="fcs/motor-thrust-n">
        <function>
          <product>
            <value> 0.0509 </value>
            <property> fcs/motor-rho-kgm3 </property>
            <sum> <property> fcs/motor-airspeed-mps </property> <property> fcs/motor-slip-mps </property> </sum>
            <property> fcs/motor-slip-mps </property>
          </product>
        </function>
      </fcs_function>
      <fcs_function name="fcs/motor-thrust-lbs">
        <function> <quotient> <property> fcs/motor-thrust-n </property> <value> 4.4482216 </value> </quotient> </function>
      </fcs_function>
    </channel>
  </flight_control>

  <aerodynamics>
    <!-- [N]'s stall blend sigma(alpha) = (1 + a + b) / ((1 + a)(1 + b)),
         a = exp(-M (alpha - alpha_0)), b = exp(M (alpha + alpha_0)); M 50, alpha_0 0.2670 -->
    <function name="aero/x8/blend-a">
      <exp> <product> <value> -50.0 </value> <difference> <property> aero/alpha-rad </property> <value> 0.2670 </value> </difference> </product> </exp>
    </function>
    <function name="aero/x8/blend-b">
      <exp> <product> <value> 50.0 </value> <sum> <property> aero/alpha-rad </property> <value> 0.2670 </value> </sum> </product> </exp>
    </function>
    <function name="aero/x8/stall-blend">
      <quotient>
        <sum> <value> 1.0 </value> <property> aero/x8/blend-a </property> <property> aero/x8/blend-b </property> </sum>
        <product>
          <sum> <value> 1.0 </value> <property> aero/x8/blend-a </property> </sum>
          <sum> <value> 1.0 </value> <property> aero/x8/blend-b </property> </sum>
        </product>
      </quotient>
    </function>
    <function name="aero/x8/attached">
      <difference> <value> 1.0 </value> <property> aero/x8/stall-blend </property> </difference>
    </function>

    <axis name="LIFT">
      <function name="aero/force/lift-alpha">
        <description> Lift with the stall blend </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <sum>
            <product>
              <property> aero/x8/attached </property>
              <sum> <value> 0.0867 </value> <product> <value> 4.0203 </value> <property> aero/alpha-rad </property> </product> </sum>
            </product>
            <product>
              <property> aero/x8/stall-blend </property> <value> 2.0 </value>
              <abs> <sin> <property> aero/alpha-rad </property> </sin> </abs>
              <sin> <property> aero/alpha-rad </property> </sin>
              <cos> <property> aero/alpha-rad </property> </cos>
            </product>
          </sum>
        </product>
      </function>
      <function name="aero/force/lift-q">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> aero/ci2vel </property> <property> velocities/q-aero-rad_sec </property>
          <value> 3.87 </value>
        </product>
      </function>
      <function name="aero/force/lift-de">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> fcs/elevator-pos-rad </property> <value> 0.2781 </value>
        </product>
      </function>
    </axis>

    <axis name="DRAG">
      <function name="aero/force/drag-alpha">
        <description> The fitted polynomial with the stall blend </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <sum>
            <product>
              <property> aero/x8/attached </property>
              <sum>
                <value> 0.0197 </value>
                <product> <value> 0.0791 </value> <property> aero/alpha-rad </property> </product>
                <product> <value> 1.0555 </value> <property> aero/alpha-rad </property> <property> aero/alpha-rad </property> </product>
              </sum>
            </product>
            <product>
              <property> aero/x8/stall-blend </property> <value> 2.0 </value>
              <sin> <property> aero/alpha-rad </property> </sin>
              <sin> <property> aero/alpha-rad </property> </sin>
            </product>
          </sum>
        </product>
      </function>
      <function name="aero/force/drag-beta">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <sum>
            <product> <value> -0.0058 </value> <property> aero/beta-rad </property> </product>
            <product> <value> 0.1478 </value> <property> aero/beta-rad </property> <property> aero/beta-rad </property> </product>
          </sum>
        </product>
      </function>
      <function name="aero/force/drag-de">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> fcs/elevator-pos-rad </property> <property> fcs/elevator-pos-rad </property>
          <value> 0.0633 </value>
        </product>
      </function>
    </axis>

    <axis name="SIDE">
      <function name="aero/force/side">
        <product>
          <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <sum>
            <product> <value> -0.2239 </value> <property> aero/beta-rad </property> </product>
            <product> <value> -0.1374 </value> <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> </product>
            <product> <value> 0.0839 </value> <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> </product>
            <product> <value> 0.0433 </value> <property> fcs/aileron-pos-rad </property> </product>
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
            <product> <value> -0.0849 </value> <property> aero/beta-rad </property> </product>
            <product> <value> -0.4042 </value> <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> </product>
            <product> <value> 0.0555 </value> <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> </product>
            <product> <value> 0.1202 </value> <property> fcs/aileron-pos-rad </property> </product>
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
            <value> 0.0227 </value>
            <product> <value> -0.4629 </value> <property> aero/alpha-rad </property> </product>
            <product> <value> -1.3012 </value> <property> aero/ci2vel </property> <property> velocities/q-aero-rad_sec </property> </product>
            <product> <value> -0.2292 </value> <property> fcs/elevator-pos-rad </property> </product>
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
            <product> <value> 0.0283 </value> <property> aero/beta-rad </property> </product>
            <product> <value> 0.0044 </value> <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> </product>
            <product> <value> -0.0720 </value> <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> </product>
            <product> <value> -0.0034 </value> <property> fcs/aileron-pos-rad </property> </product>
          </sum>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
