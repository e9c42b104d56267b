<scene version="3.0.0">
    <bsdf type="diffuse" id="red">
        <spectrum name="reflectance" filename="spectrum_file_bad.spd"/>
    </bsdf>
</scene>
