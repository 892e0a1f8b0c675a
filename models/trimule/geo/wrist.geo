// wrist.geo -- TriMule wrist, the C-axis body of the A/C head (method.md §7: "Ø220 housing with
// a fork to the A axis"). Steel. Units mm.
//
// Body frame (kinematics/trimule.rs): rotation R Rz(C), origin W (the wrist centre, A + 200 w).
// z = w (the C axis, joint wrist_C platform -> wrist), x = the A axis (joint wrist_A
// wrist -> spindle). Both joints at (0, 0, 0).
//
// Geometry (our design): a gimbal ring, outer R 140, bore R 110, z in [-50, 50], turning about
// z in the platform's housing (bore R 140, see platform.geo); the spindle (R 80) swings about
// x inside it on trunnions in two bores R 25 on the x axis through the wall (|x| in
// [110, 140]). The fork of the sketch is this ring: its bore (Ø220) is the sketch's Ø220.
// The spindle clears the bore for |A| up to about 24 deg (80/cos A + 50 tan A <= 110); home
// A = 12.9 deg. The C drive and its motor are not modelled (concentrated masses in the model
// file).
// Physical groups (condensed junctions):
//   "R_platform" : outer surface R 140 (with the two bore openings) (wrist_C; centroid 0);
//   "R_spindle"  : both A-axis bores (wrist_A; centroid 0);
//   "wrist"      : the volume.
Include "common.geo";
If (!Exists(h))
  h = 20;
EndIf
Mesh.MeshSizeMax = h * sf;
Cylinder(1) = {0, 0, -50, 0, 0, 100, 140};
Cylinder(2) = {0, 0, -51, 0, 0, 102, 110};
Cylinder(3) = {-141, 0, 0, 282, 0, 0, 25};
BooleanDifference(10) = {Volume{1}; Delete;}{Volume{2, 3}; Delete;};

ca = 2; cr = 140; cx = 0; cy = 0; cz = 0; t0 = -50; t1 = 50;
Call CylSel;
Physical Surface("R_platform") = {sel()};
ca = 0; cr = 25; cy = 0; cz = 0; t0 = -20; t1 = 16;
cx = 125;
Call CylSel;
g() = sel();
t0 = -16; t1 = 20;
cx = -125;
Call CylSel;
g() += sel();
Physical Surface("R_spindle") = {g()};
Physical Volume("wrist") = Volume{:};
