// fricoll granular stress: body of correct(volVectorField& fld) of the
// vectorCodedSource on U, called by simpleFoam after each momentum solve and
// after each pressure correction.
//
// 1. With "unidirectional yes" (the 1-D column of a uniform channel, where mass
//    conservation with an impermeable bed and free surface gives u = u(y) e
//    exactly) the velocity is projected on the flow direction e. Round-off in
//    the cross-stream component would otherwise couple to the pressure
//    equation and, with the tangent viscosity of the newton linearization much
//    smaller than the secant one, grow from iteration to iteration.
// 2. Forces: once per iteration, on the momentum solution, the shear force of
//    every wall patch with the coefficients of the matrix just solved (stored
//    by granularStressAddSup.C): -rho sum((nuA + nuF) snGrad(U) & e + explicit)
//    |Sf| for the viscous flux, rho sum(slide (U & e)) |Sf| for Coulomb
//    sliding, printed with the weight's downslope component rho g sin(theta) V:
//    "fricoll: forces [N] weight W <patch> F ...".
// 3. Convergence: once per iteration the discharge q = int(U & e) dV / A (A =
//    the column's bed area) is compared with the previous iteration's; after
//    "dischargeChecks" consecutive iterations with a relative change below
//    "dischargeTolerance" the run writes its fields and ends.
// 0. Free-surface scenarios ("normalStress pressure", interFoam): the air's
//    percolation through dry grains (percolationVelocity, none by default) and
//    the report of the discharge and the suspension volume, once per time step.
if (coeffs_.getOrDefault<word>("normalStress", "overburden") == "pressure")
{
    fricoll::percolateAir(coeffs_, mesh_);
    fricoll::reportScenario(coeffs_, mesh_, fld);
    return;
}
vector e(coeffs_.get<vector>("flowDirection"));
e /= mag(e);
if (coeffs_.get<bool>("unidirectional"))
{
    fld.primitiveFieldRef() = e*(e & fld.primitiveField());
    fld.correctBoundaryConditions();
}

static label lastIndex = -1;
static scalar qPrev = 0;
static label nSteady = 0;
const Time& runTime = mesh_.time();
if (runTime.timeIndex() != lastIndex)
{
    const scalar tol = coeffs_.get<scalar>("dischargeTolerance");
    const label nChecks = coeffs_.get<label>("dischargeChecks");
    const scalar area = coeffs_.get<scalar>("bedArea");
    const scalar q = gSum((e & fld.primitiveField())*mesh_.V())/area;
    const scalar change = mag(q - qPrev)/max(mag(q), VSMALL);
    nSteady = (lastIndex >= 0 && change < tol) ? nSteady + 1 : 0;
    Info<< "fricoll: discharge " << q << " relative change " << change << nl;
    if (mesh_.foundObject<surfaceScalarField>("fricollWallImplicit"))
    {
        const fricoll::StressLaw law(coeffs_);
        const surfaceScalarField& wImp =
            mesh_.lookupObject<surfaceScalarField>("fricollWallImplicit");
        const surfaceScalarField& wExp =
            mesh_.lookupObject<surfaceScalarField>("fricollWallExplicit");
        const surfaceScalarField& wSlide =
            mesh_.lookupObject<surfaceScalarField>("fricollWallSlide");
        OStringStream forces;
        forces.precision(17);
        forces << "fricoll: forces [N] weight "
            << law.rho*law.g*law.sinTheta*gSum(mesh_.V().field());
        forAll(mesh_.boundary(), patchi)
        {
            const fvPatch& pp = mesh_.boundary()[patchi];
            if (!isA<wallFvPatch>(pp))
            {
                continue;
            }
            const scalarField uWall(fld.boundaryField()[patchi].snGrad() & e);
            const scalarField uCell(fld.boundaryField()[patchi].patchInternalField() & e);
            const scalar force = law.rho*gSum
            (
                (
                  - wImp.boundaryField()[patchi]*uWall
                  - wExp.boundaryField()[patchi]
                  + wSlide.boundaryField()[patchi]*uCell
                )*pp.magSf()
            );
            forces << " " << pp.name() << " " << force;
        }
        Info<< forces.str().c_str() << nl;
    }
    qPrev = q;
    lastIndex = runTime.timeIndex();
    if (nSteady >= nChecks)
    {
        Info<< "fricoll: converged in " << runTime.timeName()
            << " iterations (discharge steady to " << tol << " for "
            << nChecks << " iterations)" << nl;
        const_cast<Time&>(runTime).writeAndEnd();
    }
}
