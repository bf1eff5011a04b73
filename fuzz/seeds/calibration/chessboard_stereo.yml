%YAML:1.0
---
# mealassist stereo calibration. Left camera frame: x right, y down, z forward (mm);
# p_right = R * p_left + T. Rig frame: origin midway between the cameras, X toward
# the left camera, Y up, Z forward. angle_model: camera1 = right (X = -L/2),
# camera2 = left (X = +L/2), fitted from K, D, R, T (see README, section stereo).
image_width: 640
image_height: 480
K_left: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3386960400613930e+02, 0., 3.3973406506515585e+02, 0.,
       5.3413660284533785e+02, 2.3583098306644357e+02, 0., 0., 1. ]
D_left: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -2.9705042173606711e-01, 1.6591181411431141e-01,
       1.3997519951385558e-03, -2.8646196681558783e-04,
       -1.4118083512097299e-01 ]
K_right: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3716711404529667e+02, 0., 3.2505583697754611e+02, 0.,
       5.3732506857140061e+02, 2.5008840209128090e+02, 0., 0., 1. ]
D_right: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -3.0545672155161302e-01, 2.0573115180588561e-01,
       -4.4224904003292291e-04, 1.1884766073924397e-04,
       -1.7188353804125020e-01 ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 9.9998950552093624e-01, 3.3242075325290955e-03,
       3.1525374342257799e-03, -3.3071718306943382e-03,
       9.9997998504914698e-01, -5.3937107440178217e-03,
       -3.1704041502275222e-03, 5.3832281568356585e-03,
       9.9998048450564059e-01 ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -8.3141020568586953e+01, 9.1390845700080747e-01,
       1.4974290267513973e-01 ]
rms_reprojection_px: 1.8881291450451029e-01
rms_epipolar_px: 1.3982149828553786e-01
opencv_sample_epipolar_px: 2.3761314815945095e-01
pairs_used: 6
angle_model:
   L_mm: 8.3146178221195939e+01
   camera1_right:
      alpha_deg: 6.1566017783063188e+01
      beta_deg: 4.8136522564962625e+01
      theta0_deg: 9.0103187805523220e+01
      phi0_deg: 9.0153262569023440e+01
      roll_deg: 6.3006127278435675e-01
      centre_x_px: 3.2505583697754611e+02
      centre_y_px: 2.5008840209128090e+02
   camera2_left:
      alpha_deg: 6.1876717090799211e+01
      beta_deg: 4.8390984808011730e+01
      theta0_deg: 8.9919172358112291e+01
      phi0_deg: 8.9846228384412782e+01
      roll_deg: 4.4008486345329650e-01
      centre_x_px: 3.3973406506515585e+02
      centre_y_px: 2.3583098306644357e+02
