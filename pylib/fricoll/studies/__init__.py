"""fricoll.studies"""
