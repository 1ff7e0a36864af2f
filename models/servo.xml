<!--
  The feed drive with a servo drive (docs/drive.md): the machine of feeddrive.xml, and instead of
  its ideal thrust a drive body on the ground-mounted ball screw, coupled to the table's nut by
  the screw-nut spring, pushed by the motor. Load it with
    .venv/bin/python -m mujoco.viewer --mjcf models/servo.xml

  Numbers. The drive's numbers are the preset servo-v0.01's (feeddrive_mj.inputs.presets,
  docs/drive.md "The preset servo-v0.01"), in the paper's dimensionless units (eq 22); the
  machine's are feeddrive.xml's. The one source of truth is the scenario:
  feeddrive_mj.engines.mujoco.model.apply_drive() rewrites every number below by element name
  (and removes feeddrive.xml's ideal thrust, its sensor, and the actuators a drive without
  integral or force lag does not have); tests/test_servo.py checks that this file is exactly what
  it gives for servo-v0.01.

  The loops (position P, velocity PI, feedforward) are not in this file: the control callback of
  feeddrive_mj/engines/mujoco/servo.py sets the motor's force command and the velocity error at
  every RK4 stage; their states are the activations of the actuators "motor" (the force lag) and
  "velocity_integral" (the integral), integrated by MuJoCo's RK4 with the machine.
-->
<mujoco model="feeddrive servo">
  <include file="feeddrive.xml"/>

  <worldbody>
    <!-- The drive: what the screw's rotation moves, reduced to the nut's travel u along world x
         (the screw stays ground-mounted: the drive body slides on the world, not on the base).
         Body frame at the screw axis, z = H - H_P = -0.01 (H = 0.01, H_P = 0.02: Section 3) [L];
         qpos of u is the drive coordinate u. -->
    <body name="drive" pos="0 0 -0.01" childclass="feeddrive">
      <!-- m_d = 0.1: drive inertia J (2 pi / lead)^2 reflected to the nut's travel, servo-v0.01
           (docs/drive.md) [m]. The drive only translates, so its rotational inertia never
           enters the dynamics: isotropic, that of a cube of side 0.1 L (physically
           realizable). -->
      <inertial pos="0 0 0" mass="0.1" diaginertia="1.6666666666666666e-4 1.6666666666666666e-4 1.6666666666666666e-4"/>
      <!-- c_d = 0: viscous drag of the drive, servo-v0.01 [k2 sqrt(m/k2)] -->
      <joint name="u" type="slide" axis="1 0 0" damping="0"/>
      <!-- The nut's seat on the drive: at a = 0.1 along x (Section 3) [L], so that it meets the
           table's site "nut" when u = xi = X_T - a (the screw-nut spring unstretched). -->
      <site name="drive_nut" pos="0.1 0 0"/>
      <!-- Visual: the rotating parts' collar on the screw, beside the nut. -->
      <geom name="drive_collar" class="visual" type="cylinder" material="nut_mat"
          size="0.009 0.004" pos="0.1 0 0" zaxis="1 0 0"/>
    </body>
  </worldbody>

  <actuator>
    <!-- The screw-nut spring: f_P = k_a (u - xi) + c_a (u' - xi') along world x at the table's
         nut, -f_P on the drive (site transmission from drive_nut: length xi - u, moment dX_T/dq
         on the machine and -1 on u). Bias only (gain 0, no control):
         force = -k_a length - c_a velocity. k_a = 50 [k2], c_a = 0.05 [sqrt(k2 m)]:
         servo-v0.01 (docs/drive.md). -->
    <general name="screw_nut" class="feeddrive" site="nut" refsite="drive_nut"
        gear="1 0 0 0 0 0" gainprm="0" biastype="affine" biasprm="0 -50 -0.05"/>
    <!-- The motor force F_m on u. With a force lag tau_c > 0 its activation is F_m,
         tau_c F_m' = F_cmd - F_m (dyntype filter, dynprm tau_c); servo-v0.01 has tau_c = 0:
         F_m = F_cmd = ctrl. Unit gain [k2 L]. -->
    <general name="motor" class="feeddrive" joint="u" gear="1"/>
    <!-- The velocity loop's integral z, z' = e_v (dyntype integrator; ctrl = e_v): a state
         only, no force (gain 0). Removed for a drive without T_i. -->
    <general name="velocity_integral" class="feeddrive" joint="u" dyntype="integrator"
        gainprm="0"/>
  </actuator>
</mujoco>
