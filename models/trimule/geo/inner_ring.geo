// inner_ring.geo -- TriMule inner ring of the passive RP limb (method.md §7: Ø270/Ø210 x 200
// ring with trunnions on y'). Steel. Units mm.
//
// Body frame (kinematics/trimule.rs): rotation R = Rx(psi) Ry(theta), origin B. z = ram axis w,
// y = the base link's y' (the inner ring's pivot axis, joint inner_ring_R), x = z cross y.
// Joints at home in this frame: inner_ring_R at (0,0,0) about y; ram_P guide around the z axis
// (the ram passes through the bore; A is at (0,0,q4)).
//
// Geometry:
//   ring: outer R 135, bore R 105 (ram R 100: 5 mm radial for the guide liner), z in [-100, 100];
//   trunnions on y, stepped: neck R 35 for |y| in [128, 168] (starts inside the ring wall;
//   ends inside the base link's curved bore R 172, which at the neck's edge |x| = 35 is at
//   |y| = 168.4),
//   journal R 25 for |y| in [168, 195] (in the bearing bores of the base link's central ring
//   wall, R 172..195; see base_link.geo).
// Physical groups:
//   "R_base" : both journal surfaces (inner_ring_R, condensed; centroid (0,0,0));
//   "guide"  : the bore R 105, z in [-100, 100] (ram_P guide side, condensed; centroid 0);
//   "inner_ring" : the volume.
Include "common.geo";
If (!Exists(h))
  h = 18;
EndIf
Mesh.MeshSizeMax = h * sf;
Cylinder(1) = {0, 0, -100, 0, 0, 200, 135};
Cylinder(2) = {0, 128, 0, 0, 40, 0, 35};
Cylinder(3) = {0, 168, 0, 0, 27, 0, 25};
Cylinder(4) = {0, -128, 0, 0, -40, 0, 35};
Cylinder(5) = {0, -168, 0, 0, -27, 0, 25};
BooleanUnion(10) = {Volume{1}; Delete;}{Volume{2:5}; Delete;};
Cylinder(11) = {0, 0, -101, 0, 0, 202, 105};
BooleanDifference(20) = {Volume{10}; Delete;}{Volume{11}; Delete;};

ca = 1; cr = 25; cx = 0; cz = 0; t0 = -13.5; t1 = 13.5;
cy = 181.5;
Call CylSel;
g1() = sel();
cy = -181.5;
Call CylSel;
g1() += sel();
Physical Surface("R_base") = {g1()};
ca = 2; cr = 105; cx = 0; cy = 0; cz = 0; t0 = -100; t1 = 100;
Call CylSel;
Physical Surface("guide") = {sel()};
Physical Volume("inner_ring") = Volume{:};
