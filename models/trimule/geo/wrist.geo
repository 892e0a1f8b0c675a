// wrist.geo -- TriMule wrist, the C-axis body of the A/C head (method.md §7: "Ø220 housing with
// a fork to the A axis"). Steel. Units mm.
//
// Body frame (kinematics/trimule.rs): rotation R Rz(C), origin W (the wrist centre, A + 200 w).
// z = w (the C axis, joint wrist_C platform -> wrist), x = the A axis (joint wrist_A
// wrist -> spindle). Both joints at (0, 0, 0).
//
// Geometry (our design): a gimbal ring, outer R 180, bore R 150, z in [-35, 35], turning about
// z in the platform's housing (bore R 180, see platform.geo); the spindle (R 80) swings about
// x inside it on trunnions in two bores R 20 on the x axis through the wall (|x| in
// [150, 180]). The fork of the sketch is this ring. Deviation: bore Ø300 instead of Ø220, so
// that the spindle clears it up to |A| = 45 deg (80/cos A + 35 tan A <= 150; the workspace
// disc needs A up to about 42 deg). The C drive and its motor are not modelled (concentrated
// masses in the model file).
// Physical groups (condensed junctions):
//   "R_platform" : the two flat annular faces z = ±35 (the C bearing seats) (wrist_C; centroid 0);
//   "R_spindle"  : both A-axis bores (wrist_A; centroid 0);
//   "wrist"      : the volume.
Include "common.geo";
If (!Exists(h))
  h = 20;
EndIf
Mesh.MeshSizeMax = h * sf;
Cylinder(1) = {0, 0, -35, 0, 0, 70, 180};
Cylinder(2) = {0, 0, -36, 0, 0, 72, 150};
Cylinder(3) = {-181, 0, 0, 362, 0, 0, 20};
BooleanDifference(10) = {Volume{1}; Delete;}{Volume{2, 3}; Delete;};

// R_platform: the C bearing seats, the ring's two flat annular faces z = +-35 (not the outer
// cylinder, which the A-axis bores cut: the two junctions would share nodes there).
top() = Surface In BoundingBox{-181, -181, 34.9, 181, 181, 35.1};
bot() = Surface In BoundingBox{-181, -181, -35.1, 181, 181, -34.9};
Physical Surface("R_platform") = {top(), bot()};
ca = 0; cr = 20; cy = 0; cz = 0; t0 = -19; t1 = 16;
cx = 164;
Call CylSel;
g() = sel();
t0 = -16; t1 = 19;
cx = -164;
Call CylSel;
g() += sel();
Physical Surface("R_spindle") = {g()};
Physical Volume("wrist") = Volume{:};
