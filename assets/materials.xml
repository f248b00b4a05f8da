  <asset>
    <texture name="sky_tex" type="skybox" builtin="gradient" rgb1="0.55 0.68 0.85"
             rgb2="0.95 0.96 0.98" width="256" height="256"/>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.42 0.44 0.40"
             rgb2="0.50 0.52 0.48" width="512" height="512"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="12 12" reflectance="0.05"/>
    <material name="base_mat" rgba="0.25 0.25 0.28 1"/>
    <material name="link1_mat" rgba="0.95 0.62 0.10 1"/>
    <material name="link2_mat" rgba="0.95 0.62 0.10 1"/>
    <material name="link3_mat" rgba="0.20 0.45 0.85 1"/>
    <material name="motor_mat" rgba="0.30 0.30 0.33 1"/>
    <material name="cylinder_mat" rgba="0.75 0.75 0.78 1" specular="0.8" shininess="0.6"/>
    <material name="payload_mat" rgba="0.80 0.15 0.15 1"/>
    <material name="strain_mat" rgba="1.0 1.0 0.2 1"/>
  </asset>
