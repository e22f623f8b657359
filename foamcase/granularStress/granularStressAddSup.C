// fricoll granular stress: body of addSup(fvMatrix<vector>& eqn, const label fieldi)
// of a vectorCodedSource on U. Uses fricoll::StressLaw (granularStressLaw.H).
//
// The stress is evaluated on faces, where the discrete momentum balance is
// written: for each face the shear rate comes from the face gradient (the
// interpolated cell gradient with its normal part replaced by snGrad), the
// effective normal stress from the face height. With linearization newton the
// implicit part uses the face's tangent coefficient nuA and the difference to
// the secant viscosity nuS = tau/(rho gammaDot) is an explicit flux along the
// flow direction e (the downslope direction of the uniform channel), so that
// at convergence the face stress is exactly rho nuS gradU:
//     S(U) = div(nuA grad U) + div((nuS - nuA) e (e & snGrad(U_old)))
//          + div(nuS dev2(T(grad U)))   (explicit transpose part, picard only)
// The tangent of the stress vector nuS(|g|) g of u = U & e (g = grad u) is the
// tensor nuS I + (nuT - nuS) n n, n = g/|g|, nuT = (dtau/dgammaDot)/rho: stiff
// (nuT) along the gradient, soft (nuS) across it. Its normal-normal part on a
// face of unit normal nf is nuA = c2 nuT + (1 - c2) nuS, c2 = (nf & n)^2. In
// the 1-D column every shearing face has nf parallel to g (c2 = 1, nuA = nuT);
// in a cross-section an isotropic nuT under-damps the faces along the isovels.
// Faces normal to e (the cyclic pair) carry no shear in fully developed flow
// and keep nuT, as where g = 0. The cross part of the tangent stays explicit,
// and where nuT << nuS (near the plugs) that lagged part keeps a 2-D iteration
// from contracting; "secantBlend" b moves the implicit coefficient the
// fraction b of the way to nuS, nuA + b (nuS - nuA): 0 (the default, 1-D) is
// the tangent, 1 the secant; 0.3 (fricoll's default for sections) converges
// them 2-3 times faster than the secant (picard) iteration.
// Restricting the correction to e keeps the cross-stream components, which the
// tangent would under-damp (nuT << nuS where friction dominates), implicit;
// it is exact for unidirectional flow, u = u(y, z) e. For the same reason the
// explicit transpose part, which is zero for u = u(y, z) e but acts on the
// cross-stream component like an explicit diffusion of coefficient nuS >> nuT
// (unstable), is left out with newton; picard keeps the standard form with
// nuX = nuS.
//
// Smooth walls (Coulomb sliding, Jop, Forterre & Pouliquen 2005): on the
// patches "slidingPatches" (slip for U, so no viscous flux) the wall shear
// stress mu_w sigma' u/sqrt(u^2 + uR^2), u = U & e of the wall cell, acts
// against the slip; implicit in U through its secant coefficient.
//
// Forces: the wall-face coefficients of the assembled matrix are kept, so that
// granularStressCorrect.C can print the shear force of every wall patch on the
// solved velocity with the very coefficients it was solved with: the forces
// then balance the weight to the linear solver's residual.
(void)fieldi;
const fricoll::StressLaw law(coeffs_);
const fvMesh& mesh = mesh_;
const volVectorField& U = eqn.psi();

// Free-surface scenarios (interFoam, "normalStress pressure"): the effective
// normal stress comes from the solved pressure, not from the overburden of
// the uniform channel; see fricoll::addPressureBasedStress. The steady cases
// ("normalStress overburden", the default) go on below unchanged.
if (coeffs_.getOrDefault<word>("normalStress", "overburden") == "pressure")
{
    fricoll::addPressureBasedStress(law, coeffs_, mesh, eqn);
    return;
}

const fricoll::FaceGradient fg(U);
const volTensorField& gradU = fg.gradU;
const surfaceVectorField& nf = fg.nf;
const surfaceVectorField& snGradU = fg.snGradU;
const surfaceTensorField& gradUf = fg.gradUf;
const surfaceScalarField& gammaDot = fg.gammaDot;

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

const vector e(law.flowDirection);
const scalar blend = coeffs_.getOrDefault<scalar>("secantBlend", 0);  // [0, 1]
if (law.newton)
{
    // anisotropic tangent: nuA = c2 nuT + (1 - c2) nuS on each face (see above),
    // moved towards the secant by "secantBlend" (0: the tangent, 1: the secant)
    const surfaceVectorField gu(gradUf & e);
    forAll(nuT, facei)
    {
        nuT[facei] = law.faceTangent(nuS[facei], nuT[facei], nf[facei], gu[facei], blend);
    }
    forAll(nuT.boundaryField(), patchi)
    {
        fvsPatchScalarField& pT = nuT.boundaryFieldRef()[patchi];
        const fvsPatchScalarField& pS = nuS.boundaryField()[patchi];
        const fvsPatchVectorField& pG = gu.boundaryField()[patchi];
        const fvsPatchVectorField& pN = nf.boundaryField()[patchi];
        forAll(pT, i)
        {
            pT[i] = law.faceTangent(pS[i], pT[i], pN[i], pG[i], blend);
        }
    }
}

eqn += fvm::laplacian(nuT, U);
if (law.newton)
{
    eqn += fvc::div((nuS - nuT)*mesh.magSf()*(e*(e & snGradU)));
}
else
{
    eqn += fvc::div(mesh.Sf() & (nuS*dev2(T(gradUf))));
}

// Coulomb sliding on the smooth-wall patches, and the wall coefficients
const wordList sliding(coeffs_.get<wordList>("slidingPatches"));
const scalar muW = coeffs_.get<scalar>("wallFriction");
const scalar uR = coeffs_.get<scalar>("slipVelocityFloor");
const scalar nuFluid = coeffs_.get<scalar>("fluidKinematicViscosity");
volScalarField::Internal slideCoeff
(
    IOobject("fricollSlideCoeff", mesh.time().timeName(), mesh),
    mesh,
    dimensionedScalar(dimless/dimTime, Zero)
);
const fvBoundaryMesh& patches = mesh.boundary();
labelHashSet slidingIds;
for (const word& name : sliding)
{
    const label patchi = patches.findPatchID(name);
    if (patchi < 0)
    {
        FatalIOErrorInFunction(coeffs_)
            << "entry 'slidingPatches': no patch " << name << exit(FatalIOError);
    }
    slidingIds.insert(patchi);
}
if (muW < 0 || (slidingIds.size() && !(uR > 0)))
{
    FatalIOErrorInFunction(coeffs_)
        << "entries 'wallFriction' = " << muW << " (>= 0) and 'slipVelocityFloor' = "
        << uR << " (> 0 with sliding patches)" << exit(FatalIOError);
}
// the wall-face coefficients of this matrix, for the force report of
// granularStressCorrect.C: implicit (nuA + nu fluid), explicit flux density
// ((nuS - nuA) snGrad(U_old) & e) and sliding (secant Coulomb coefficient)
if (!mesh.foundObject<surfaceScalarField>("fricollWallImplicit"))
{
    for (const word name : {"fricollWallImplicit", "fricollWallExplicit", "fricollWallSlide"})
    {
        surfaceScalarField* f = new surfaceScalarField
        (
            IOobject(name, mesh.time().timeName(), mesh),
            mesh,
            dimensionedScalar(dimless, Zero)
        );
        f->store();
    }
}
surfaceScalarField& wImp = mesh.lookupObjectRef<surfaceScalarField>("fricollWallImplicit");
surfaceScalarField& wExp = mesh.lookupObjectRef<surfaceScalarField>("fricollWallExplicit");
surfaceScalarField& wSlide = mesh.lookupObjectRef<surfaceScalarField>("fricollWallSlide");
forAll(patches, patchi)
{
    fvsPatchScalarField& pI = wImp.boundaryFieldRef()[patchi];
    fvsPatchScalarField& pE = wExp.boundaryFieldRef()[patchi];
    fvsPatchScalarField& pL = wSlide.boundaryFieldRef()[patchi];
    pI = nuT.boundaryField()[patchi] + nuFluid;
    pE = Zero;
    if (law.newton)
    {
        pE = (nuS.boundaryField()[patchi] - nuT.boundaryField()[patchi])
            *(snGradU.boundaryField()[patchi] & e);
    }
    pL = Zero;
    if (slidingIds.found(patchi))
    {
        const labelUList& cells = patches[patchi].faceCells();
        const vectorField& pC = Cf.boundaryField()[patchi];
        forAll(cells, i)
        {
            const label c = cells[i];
            const scalar u = U[c] & e;
            const scalar tauK = muW*law.sigmaEff(pC[i].y())/law.rho;  // [m^2/s^2]
            const scalar root = Foam::sqrt(u*u + uR*uR);
            pL[i] = tauK/root;  // [m/s]: wall stress/rho = pL u
            slideCoeff[c] += tauK*patches[patchi].magSf()[i]/(root*mesh.V()[c]);
        }
    }
}
if (slidingIds.size())
{
    eqn -= fvm::Sp(slideCoeff, U);
}

// The granular viscosity as a cell field "nuGranular" [m^2/s] (the mean of the
// secant face values of each cell), registered with AUTO_WRITE so that it is
// written with U and p at every write time, the last one included; likewise
// the cell shear rate "shearRate".
fricoll::writtenField(mesh, "nuGranular", dimViscosity) = fvc::average(nuS);
// and the shear rate sqrt(2) |symm(grad U)| of the cell gradient, "shearRate" [1/s]
fricoll::writtenField(mesh, "shearRate", dimless/dimTime) = Foam::sqrt(2.0)*mag(symm(gradU));
