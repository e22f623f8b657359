// fricoll granular stress: body of addSup(fvMatrix<vector>& eqn, const label fieldi)
// of a vectorCodedSource on U. Uses fricoll::StressLaw (granularStressLaw.H).
//
// The stress is evaluated on faces, where the discrete momentum balance is
// written: for each face the shear rate comes from the face gradient (the
// interpolated cell gradient with its normal part replaced by snGrad), the
// effective normal stress from the face height. With linearization newton the
// implicit part uses the tangent viscosity nuT = (dtau/dgammaDot)/rho and the
// difference to the secant viscosity nuS = tau/(rho gammaDot) is an explicit
// flux along the flow direction e (the downslope direction of the uniform
// channel), so that at convergence the face stress is exactly rho nuS gradU:
//     S(U) = div(nuT grad U) + div((nuS - nuT) e (e & snGrad(U_old)))
//          + div(nuS dev2(T(grad U)))   (explicit transpose part, picard only)
// Restricting the correction to e keeps the cross-stream components, which the
// tangent would under-damp (nuT << nuS where friction dominates), implicit;
// it is exact for unidirectional flow, u = u(y) e. For the same reason the
// explicit transpose part, which is zero for u = u(y) e but acts on the
// cross-stream component like an explicit diffusion of coefficient nuS >> nuT
// (unstable), is left out with newton; picard keeps the standard form with
// nuX = nuS. Use picard for general flows.
(void)fieldi;
const fricoll::StressLaw law(coeffs_);
const fvMesh& mesh = mesh_;
const volVectorField& U = eqn.psi();

const volTensorField gradU(fvc::grad(U));
const surfaceVectorField nf(mesh.Sf()/mesh.magSf());
const surfaceVectorField snGradU(fvc::snGrad(U));
surfaceTensorField gradUf(fvc::interpolate(gradU));
gradUf += nf*(snGradU - (nf & gradUf));
const surfaceScalarField gammaDot(Foam::sqrt(2.0)*mag(symm(gradUf)));

surfaceScalarField nuS
(
    IOobject("nuGranularFace", mesh.time().timeName(), mesh),
    mesh,
    dimensionedScalar(dimViscosity, Zero)
);
surfaceScalarField nuT
(
    IOobject("nuGranularTangentFace", mesh.time().timeName(), mesh),
    mesh,
    dimensionedScalar(dimViscosity, Zero)
);

const surfaceVectorField& Cf = mesh.Cf();
forAll(nuS, facei)
{
    law.viscosities
    (
        gammaDot[facei], law.sigmaEff(Cf[facei].y()), nuS[facei], nuT[facei]
    );
}
forAll(nuS.boundaryField(), patchi)
{
    fvsPatchScalarField& pS = nuS.boundaryFieldRef()[patchi];
    fvsPatchScalarField& pT = nuT.boundaryFieldRef()[patchi];
    const fvsPatchScalarField& pG = gammaDot.boundaryField()[patchi];
    const fvsPatchVectorField& pC = Cf.boundaryField()[patchi];
    forAll(pS, i)
    {
        law.viscosities(pG[i], law.sigmaEff(pC[i].y()), pS[i], pT[i]);
    }
}

eqn += fvm::laplacian(nuT, U);
if (law.newton)
{
    const vector e(law.flowDirection);
    eqn += fvc::div((nuS - nuT)*mesh.magSf()*(e*(e & snGradU)));
}
else
{
    eqn += fvc::div(mesh.Sf() & (nuS*dev2(T(gradUf))));
}

// The granular viscosity as a cell field "nuGranular" [m^2/s] (the mean of the
// secant face values of each cell), registered with AUTO_WRITE so that it is
// written with U and p at every write time, the last one included.
if (!mesh.foundObject<volScalarField>("nuGranular"))
{
    volScalarField* nuCell = new volScalarField
    (
        IOobject
        (
            "nuGranular",
            mesh.time().timeName(),
            mesh,
            IOobject::NO_READ,
            IOobject::AUTO_WRITE
        ),
        mesh,
        dimensionedScalar(dimViscosity, Zero)
    );
    nuCell->store();
}
volScalarField& nuCell = mesh.lookupObjectRef<volScalarField>("nuGranular");
nuCell = fvc::average(nuS);
