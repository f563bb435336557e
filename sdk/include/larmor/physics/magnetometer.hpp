// Vector magnetometer made of a scalar (cesium) sensor and a body-fixed bias coil
// (docs/physics.md sec. 4).
//
// Units: magnetic fields in nT, frequencies in Hz, the scale factor K in Hz/nT, angles in rad.
// Vectors are in the body frame B (z_B spin axis, y_B towards the star sensor).
#pragma once

#include <Eigen/Core>

namespace larmor::physics {

// Gyromagnetic scale factor of the cesium sensor.
inline constexpr double kCesiumScaleFactor_Hz_per_nT = 3.49854;

// The bias field b^B = B0 Rz(psi0) (0, cos gamma, -sin gamma).
// gamma tilts it out of the spin plane towards -z_B (the side of the field's tail, so that its
// axial part adds to an ambient field whose tail is within 90 deg of z_B); psi0 is the azimuth
// of its transverse part from +y_B, positive about +z_B.
struct BiasField {
  double B0_nT = 0.0;
  double gamma = 0.0;  // rad
  double psi0 = 0.0;   // rad

  // B0 (-cos gamma sin psi0, cos gamma cos psi0, -sin gamma), nT in B.
  Eigen::Vector3d body_vector_nT() const;
  // Body azimuth of the transverse part, pi/2 + psi0 (not wrapped). f peaks when the
  // transverse part of the ambient field's head points here.
  double azimuth() const;
};

// Pre-flight calibration of the 1978 payload: B0 = 9957 nT, gamma = 7.78 deg, psi0 = 22.6 deg.
BiasField bias_1978_preflight();

struct ScalarMagnetometer {
  double K_Hz_per_nT = kCesiumScaleFactor_Hz_per_nT;
  BiasField bias;

  // Larmor frequency f = K |B^B + b^B| (Hz) for the ambient field's body components (nT).
  double frequency_Hz(const Eigen::Vector3d& field_body_nT) const;
};

// Closed form without coning (sec. 4.2), for an ambient field of magnitude Bg_nT whose tail
// makes the angle theta (rad) with z_B:
//   f(psi) = K sqrt(X) sqrt(1 - k^2 sin^2(psi / 2)),
// where psi is the body azimuth of the field head's transverse part minus the bias azimuth
// (so xi = psi/2 is "half the spin phase from the maximum").
// X = Bg^2 + B0^2 + 2 Bg B0 sin(theta + gamma): the squared peak field, nT^2.
double peak_X_nT2(double Bg_nT, double theta, const BiasField& bias);
// k^2 = 4 Bg B0 sin(theta) cos(gamma) / X: the elliptic parameter m (dimensionless).
double modulus_k2(double Bg_nT, double theta, const BiasField& bias);
// f(psi) of the closed form above, Hz.
double no_coning_frequency_Hz(
    double Bg_nT, double theta, const BiasField& bias, double K_Hz_per_nT, double psi);

}  // namespace larmor::physics
